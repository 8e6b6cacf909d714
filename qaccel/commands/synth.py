"""``qaccel synth``: Yosys cell counts, OSU018 area, OpenSTA timing and FPGA figures into build/NAME/
(``report.json``, ``report.md``, ``metrics.json``); with ``--learn`` of the on-chip learner
(``qlearner_top``, docs/spec.md section 9) into build/NAME/synth_learn/."""

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from qaccel.flow.ecc import inference_costs
from ..errors import FieldError, UserError
from qaccel.flow.eight import EIGHT_TOP, synthesize_eight
from qaccel.runs.eight import AGENTS
from qaccel.flow.learn import PIPELINED_TOP, synthesize_learner
from qaccel.backends.learners import LEARNERS, check_learner, choose_learner
from gateware.learn.pipelined import DEFAULT_STAGES, stages_for
from qaccel.backends.iverilog.learner import TOP as LEARNER_TOP
from ..learnconfig import DEFAULT_Q_BITS, MAX_Q_BITS, MIN_Q_BITS, TIES, LearnConfig
from ..maps import build_name
from qaccel.report.metrics import metrics_from_synth, write_metrics
from ..pack import pack, saturation_warning
from qaccel.report.flow import synth_markdown, write_json
from ..runconfig import DEFAULT_COUNTER_BITS, RunConfig
from ..synth import FPGA_DEVICES, synthesize
from qaccel.backends.verilog import TOP, build_top
from ..tools import quiet
from ..word import DEFAULT_VALUE_BITS
from .common import (add_agents, add_arch, add_ecc, add_map, add_qtable, add_quiet, get_map, get_qtable,
                     int_arg)

HELP = ("synthesise the accelerator for a map: cells, transistors, 180 nm area, timing, FPGA "
        "(build/NAME/report.json, report.md and metrics.json); --learn: the on-chip learner")


def add_arguments(p):
    add_map(p, starts=True)
    add_qtable(p, required=False)
    p.add_argument("--actions", type=int_arg, choices=(4, 8), default=None,
                   help="action count when no --qtable is given, default 4 (the area does not depend on "
                        "the table's values)")
    p.add_argument("--liberty", metavar="FILE", help="liberty file (default OSU018 from qflow-tech-osu018)")
    p.add_argument("--fpga", choices=tuple(FPGA_DEVICES), help="also place and route for this FPGA")
    p.add_argument("--clock-ns", type=float, default=None, help="STA clock period in ns (Fmax does not depend on it)")
    add_arch(p)
    add_agents(p)
    add_ecc(p)
    p.add_argument("--value-bits", type=int_arg, default=None, help=f"value width V (default {DEFAULT_VALUE_BITS})")
    p.add_argument("--episode-bits", type=int_arg, default=DEFAULT_COUNTER_BITS,
                   help=f"episode counter width (default {DEFAULT_COUNTER_BITS})")
    p.add_argument("--step-bits", type=int_arg, default=DEFAULT_COUNTER_BITS,
                   help=f"step counter width (default {DEFAULT_COUNTER_BITS})")
    p.add_argument("--learner", choices=LEARNERS, default=None,
                   help="--learn: the pipelined learner (docs/spec.md 9.9; module plearner_top, "
                        "build/NAME/synth_learn_pipelined) or the classic one (qlearner_top, build/NAME/synth_learn); "
                        "default: the pipelined one wherever it has the run's options, else the classic one (--ecc, "
                        "--fold)")
    p.add_argument("--lag", metavar="D", type=int_arg, default=0,
                   help="--learn --learner pipelined: 0 or 3 (the 3-stage design, default) or 5 (the 5-stage one; "
                        "docs/spec.md 9.9)")
    p.add_argument("--fold", metavar="ALPHA,GAMMA", type=fold_arg, default=None,
                   help="--learn: alpha and gamma as the design's constants (quantised as qaccel learn does), so "
                        "synthesis folds their multipliers into adders; the design then runs those values only "
                        "(default: run-time inputs; build/NAME/synth_learn_fold)")
    p.add_argument("--learn", action="store_true",
                   help="synthesise the on-chip learner (qlearner_top) instead, sized by --actions, --q-bits, "
                        "--episode-bits and --step-bits (default output build/NAME/synth_learn); with --agents 8 "
                        "the eight-learner top (eight_top, docs/spec.md section 9.7; build/NAME/synth_eight)")
    p.add_argument("--ties", choices=TIES, default="lowest",
                   help="--learn: with random, the learner breaks argmax ties with the PRNG (docs/spec.md 11.3)")
    p.add_argument("--wall-reward", action="store_true",
                   help="--learn: the learner with an r_wall input, the reward of a blocked move (docs/spec.md 11.1)")
    p.add_argument("--q-bits", metavar="W", type=int_arg, default=None,
                   help=f"--learn: width of a Q value, {MIN_Q_BITS}..{MAX_Q_BITS} (default {DEFAULT_Q_BITS})")
    p.add_argument("-o", "--out", metavar="DIR", help="output directory (default build/NAME, with --learn "
                                                      "build/NAME/synth_learn)")
    add_quiet(p)


def _check_common(args):
    if args.liberty and not Path(args.liberty).is_file():
        raise UserError(f"--liberty {args.liberty}: no such file")
    if args.clock_ns is not None and not 0 < args.clock_ns < float("inf"):
        raise UserError(f"--clock-ns {args.clock_ns}: expected a positive period in ns")


def _outdir(path):
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"-o {path}: cannot create the output directory ({err.strerror})") from None
    return path


def _print_areas(asic):
    print(f"{'block':<22}{'cells':>7}{'FFs':>6}{'area um2':>12}")
    for b, v in sorted(asic.blocks.items(), key=lambda kv: -kv[1].area_um2):
        print(f"{b:<22}{v.cells:>7}{v.flip_flops:>6}{v.area_um2:>12,.0f}")
    print(f"{'total':<22}{asic.total_cells:>7}{asic.total_flip_flops:>6}{asic.total_um2:>12,.0f}"
          f"  ({asic.total_mm2:.4f} mm2, OSU018 180 nm cells)")


def _print_costs(rep):
    """The memory code's cost next to no code (docs/spec.md section 10), when it was measured."""
    base = next((c for c in rep.ecc_costs if c.mode == "none"), None)
    for c in rep.ecc_costs:
        if base is None or c is base:
            continue
        print(f"ecc {c.mode}: {c.area_um2:,.0f} um2 ({c.area_um2 - base.area_um2:+,.0f}, "
              f"{100 * (c.area_um2 - base.area_um2) / base.area_um2:+.0f} % vs none), Fmax "
              f"{c.fmax_mhz} MHz (none: {base.fmax_mhz} MHz); stored bits per word "
              + ", ".join(f"{k} {v}" for k, v in c.stored_bits.items()))


def _print_timing_fpga(rep):
    t = rep.timing
    if t.fmax_mhz is None:
        print(f"timing: {t.note}")
    else:
        print(f"critical path {t.critical_path}: {t.arrival_ns:.3f} ns, Fmax {t.fmax_mhz:.1f} MHz")
    for f in rep.fpga:
        print(f"{f.device}: {f.luts_design} LUTs, {f.ffs_design} FFs, {f.brams} BRAMs, Fmax {f.fmax_mhz} MHz")


def fold_arg(text):
    """``--fold ALPHA,GAMMA``: two numbers (LearnConfig checks their range)."""
    try:
        alpha, gamma = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers ALPHA,GAMMA, got {text!r}") from None
    return alpha, gamma


def run_learn(args, grid):
    """``qaccel synth --learn``: the learner for ``grid``'s size, W, the action count and counter widths."""
    if args.qtable:
        raise UserError("--qtable: not used with --learn (the learner's Q memory is written by the run); "
                        "give --actions")
    if args.value_bits is not None:
        raise UserError(f"--value-bits {args.value_bits}: not used with --learn (the learner's policy words "
                        "hold W-bit values: give --q-bits)")
    q_bits = DEFAULT_Q_BITS if args.q_bits is None else args.q_bits
    # The design depends on the sizes only; episodes, steps, F and the rewards are inputs of the run.
    # Walls come from the map; --starts, --ties and --wall-reward add the section 11 inputs.
    fold = {} if args.fold is None else {"alpha": args.fold[0], "gamma": args.fold[1]}
    try:
        cfg = LearnConfig.make(1, 1, q_bits=q_bits, n_actions=args.actions or 4, episode_bits=args.episode_bits,
                               step_bits=args.step_bits, ecc=args.ecc, starts=args.starts, ties=args.ties,
                               lag=args.lag, **fold)
    except FieldError as err:
        if err.field in fold:
            raise UserError(f"--fold {args.fold[0]:g},{args.fold[1]:g}: {err}") from None
        raise
    if args.wall_reward:
        cfg = replace(cfg, r_wall=cfg.r_step - 1)  # any R_W other than R_T: the design has the r_wall input
    _check_common(args)
    if args.agents not in (1, AGENTS):
        raise UserError(f"--agents {args.agents} with --learn: expected 1 or {AGENTS} (docs/spec.md section 9.7)")
    if args.agents != 1 and args.ecc != "none":
        raise UserError(f"--ecc {args.ecc} with --learn --agents {args.agents}: the eight-learner top has no "
                        "memory code")
    if args.arch != "thesis":
        raise UserError(f"--arch {args.arch}: not used with --learn (give --agents 8 for the eight learners)")
    eight = args.agents == AGENTS
    learner = args.learner
    if learner is None:     # docs/spec.md 9.9: the pipelined learner unless the run needs the classic one
        learner = "classic" if eight or args.fold is not None else choose_learner(grid, cfg, "synth")
    pipelined = learner == "pipelined"
    if pipelined and eight:
        raise UserError(f"--learner pipelined with --agents {args.agents}: the eight learners are one design")
    check_learner(learner, grid, cfg, "synth")
    stages = stages_for(cfg.lag)
    if args.fold is not None and (eight or pipelined):
        raise UserError(f"--fold with {'--agents 8' if eight else '--learner pipelined'}: only the classic "
                        "learner has a folded form (QLearner(hyper=...))")
    folder = ("synth_eight" if eight else f"synth_learn_pipelined{'' if stages == DEFAULT_STAGES else stages}"
              if pipelined else "synth_learn_fold" if args.fold else "synth_learn")
    out = _outdir(Path(args.out or Path("build") / build_name(args.map) / folder))
    with quiet(args.quiet):
        if eight:
            rep = synthesize_eight(grid, cfg, out, liberty=args.liberty, fpga=args.fpga, clock_ns=args.clock_ns)
        else:
            rep = synthesize_learner(grid, cfg, out, liberty=args.liberty, fpga=args.fpga, clock_ns=args.clock_ns,
                                     learner=learner, constant_hyper=args.fold is not None)
    if args.quiet:
        return 0
    top = EIGHT_TOP if eight else PIPELINED_TOP if pipelined else LEARNER_TOP
    print(f"{grid.name}: {grid.rows}x{grid.cols}, {cfg.n_actions} actions, "
          f"{'eight-learner top' if eight else 'learner'} {top}{f' ({stages} update stages)' if pipelined else ''}"
          f"{f' (alpha_q {cfg.alpha_q}, gamma_q {cfg.gamma_q} folded)' if args.fold else ''} "
          f"(W = {cfg.q_bits}, {cfg.episode_bits}-bit episode and {cfg.step_bits}-bit step counters)")
    _print_areas(rep.asic)
    print(f"transistors (stat -tech cmos): {rep.transistors.total:,}")
    _print_timing_fpga(rep)
    _print_costs(rep)
    print("one Q update per step; updates per cycle (steps / cycles, bubbles included) are measured by "
          "qaccel flow on a hardware learning run" + (" (the pipelined learner: bench/learners.py)" if pipelined else ""))
    print(f"wrote {out / 'report.json'}, {out / 'report.md'} and {out / 'metrics.json'}")
    return 0


def run(args):
    grid = get_map(args)
    if args.learn:
        return run_learn(args, grid)
    if args.learner is not None or args.lag:
        raise UserError(f"--learner {args.learner} --lag {args.lag}: only with --learn")
    if args.q_bits is not None:
        raise UserError(f"--q-bits {args.q_bits}: only with --learn (the inference policy word's value width "
                        "is --value-bits)")
    if args.qtable:
        q = get_qtable(args, grid)
        if args.actions is not None and args.actions != q.shape[1]:
            raise UserError(f"--actions {args.actions}: the Q-table {args.qtable} has {q.shape[1]} actions")
    else:
        q = np.zeros((grid.n_states, args.actions or 4))
    if args.ties != "lowest" or args.wall_reward:
        raise UserError("--ties and --wall-reward: only with --learn (the inference tops' policy is a table's)")
    widths = RunConfig.make(1, 1, episode_bits=args.episode_bits, step_bits=args.step_bits, arch=args.arch,
                            agents=args.agents, ecc=args.ecc, starts=args.starts)
    image = pack(grid, q, DEFAULT_VALUE_BITS if args.value_bits is None else args.value_bits)
    if saturation_warning(image):  # on stdout, as the summary; with --quiet on stderr, as the warnings
        print(saturation_warning(image), file=sys.stderr if args.quiet else sys.stdout)
    out = Path(args.out or Path("build") / build_name(args.map))
    _check_common(args)
    _outdir(out)
    with quiet(args.quiet):
        rep = synthesize(build_top(image, widths), TOP, out, liberty=args.liberty, fpga=args.fpga,
                         clock_ns=args.clock_ns)
        if args.ecc != "none":            # docs/spec.md section 10: next to the same design without a code
            rep.ecc_costs = inference_costs(image, widths, out, args.liberty, ("none", args.ecc), {args.ecc: rep})
    write_json(out / "report.json", rep)
    title = f"qaccel synth: {grid.name} ({grid.rows}x{grid.cols}, {image.n_actions} actions)"
    (out / "report.md").write_text(synth_markdown(rep, title) + "\n")
    write_metrics(out / "metrics.json", metrics_from_synth(rep))
    if args.quiet:
        return 0
    print(f"{grid.name}: {grid.rows}x{grid.cols}, {image.n_actions} actions")
    _print_areas(rep.asic)
    print(f"transistors (stat -tech cmos): {rep.transistors.total:,}")
    _print_timing_fpga(rep)
    _print_costs(rep)
    print(f"wrote {out / 'report.json'}, {out / 'report.md'} and {out / 'metrics.json'}")
    return 0
