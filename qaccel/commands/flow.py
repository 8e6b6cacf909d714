"""``qaccel flow``: the whole pipeline; with no arguments, the thesis case into build/thesis4x4/."""

from pathlib import Path

from ..errors import UserError
from ..learnconfig import FLOW_RUNS, MAX_RUNS
from ..maps import build_name, parse_start
from ..qtable import ORDERS
from qaccel.report.flow import summary
from ..runconfig import RunConfig
from ..synth import FPGA_DEVICES
from ..tools import quiet
from .common import add_ecc, add_quiet, int_arg
from .scheduler import SCHEDULER_HELP

HELP = "run the whole pipeline (train, pack, simulate, Verilog, synthesis, report); default: thesis4x4"


def add_arguments(p):
    p.add_argument("--map", default="thesis4x4", metavar="NAME_OR_FILE", help="map (default thesis4x4)")
    p.add_argument("--start", metavar="A,B", help="start position (row, column)")
    p.add_argument("--qtable", metavar="Q.npy", help="use this Q-table instead of training one")
    p.add_argument("--qtable-order", choices=ORDERS, default="qaccel")
    p.add_argument("-o", "--out", metavar="DIR", help="output directory (default build/NAME)")
    p.add_argument("--fpga", default="ice40-up5k,ecp5-25k",
                   help=f"comma-separated FPGA targets from {', '.join(FPGA_DEVICES)}, or 'none'")
    p.add_argument("--liberty", metavar="FILE", help="liberty file (default OSU018 from qflow-tech-osu018)")
    p.add_argument("--train-episodes", type=int_arg, default=10000, help="training episodes (default 10000)")
    p.add_argument("--train-seed", type=int_arg, default=0, help="training seed (default 0)")
    p.add_argument("--episodes", type=int_arg, default=200, help="episodes per backend check (default 200)")
    p.add_argument("--max-steps", type=int_arg, default=100, help="step limit (default 100, as FrozenLake 4x4)")
    p.add_argument("--epsilon", type=int_arg, help="also check a run with this epsilon (0..65535) on every backend")
    p.add_argument("--seed", type=int_arg, help="xorshift32 seed of that run (default 1)")
    p.add_argument("--slippery", action="store_true", help="that run is slippery")
    p.add_argument("--learn-episodes", type=int_arg, default=10000,
                   help="thesis4x4: episodes of the on-chip learning run (default 10000; 0 skips the on-chip "
                        "learning and dynamic environment sections, and with --sweep the learners)")
    p.add_argument("--learn-runs", type=int_arg, default=FLOW_RUNS, metavar="N",
                   help=f"thesis4x4: runs of the eight-learner job, each --learn-episodes long, 8..{MAX_RUNS} "
                        f"(default {FLOW_RUNS}; docs/spec.md section 9.7)")
    p.add_argument("--dynamic-episodes", type=int_arg, default=5000,
                   help="thesis4x4: episodes of each dynamic-environment run (default 5000; 0 skips it)")
    p.add_argument("--layout", action="store_true",
                   help="also place, route and check the netlist (qaccel layout: DRC, LVS, post-route Fmax, power; "
                        "about a minute on thesis4x4) into DIR/layout; with --sweep, each configuration's")
    p.add_argument("--sweep", action="store_true",
                   help="instead: synthesise the eight thesis Table 3.1 configurations and plot area and Fmax")
    p.add_argument("--allow-drc", action="store_true",
                   help="with --layout: write the reports and exit 0 even if DRC finds errors or LVS a mismatch")
    p.add_argument("--jobs", type=int_arg, metavar="N",
                   help="with --sweep: configurations run at once, 1..64, as tasks on a local Dask cluster of N "
                        "worker processes (default: one per core; 1: one after the other in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help=f"with --sweep: {SCHEDULER_HELP} (its workers need qaccel, the tools and this folder)")
    p.add_argument("--layout-max-cells", type=int_arg, metavar="N",
                   help="with --sweep --layout: lay out configurations of at most N cells, skip the rest and say "
                        "why (default 12000: the 32x32 tops are skipped)")
    add_ecc(p)
    add_quiet(p)


def _fpgas(text):
    if text.strip().lower() in ("", "none"):
        return ()
    names = tuple(x.strip() for x in text.split(","))
    for n in names:
        if n not in FPGA_DEVICES:
            raise UserError(f"--fpga {n}: expected one of {', '.join(FPGA_DEVICES)} or 'none'")
    return names


def run(args):
    # Lazy imports: the flow and the sweep bring in the trainer (numba) and matplotlib, which
    # would add about half a second to every `qaccel --help`.
    from qaccel.flow.run import FlowConfig, run_flow
    from qaccel.flow.sweep import run_sweep

    from qaccel.flow.sweep import LAYOUT_MAX_CELLS

    fpga = _fpgas(args.fpga)
    if not args.sweep:
        for flag, value in (("--jobs", args.jobs), ("--layout-max-cells", args.layout_max_cells),
                            ("--scheduler", args.scheduler)):
            if value is not None:
                raise UserError(f"{flag}: only with --sweep")
    for flag, given in (("--layout-max-cells", args.layout_max_cells is not None), ("--allow-drc", args.allow_drc)):
        if given and not args.layout:
            raise UserError(f"{flag}: only with --layout")
    if args.jobs is not None and not 1 <= args.jobs <= 64:
        raise UserError(f"--jobs {args.jobs}: expected 1 to 64")
    if args.jobs is not None and args.scheduler is not None:
        raise UserError(f"--jobs {args.jobs}: not with --scheduler (the cluster's workers run the configurations)")
    if args.layout_max_cells is not None and args.layout_max_cells < 1:
        raise UserError(f"--layout-max-cells {args.layout_max_cells}: expected at least 1")
    if args.sweep:
        out = Path(args.out or "build/sweep")
        max_cells = LAYOUT_MAX_CELLS if args.layout_max_cells is None else args.layout_max_cells
        with quiet(args.quiet):
            text = run_sweep(out, fpga=fpga, liberty=args.liberty, learner=args.learn_episodes != 0,
                             layout=args.layout, ecc=args.ecc, jobs=args.jobs, allow_drc=args.allow_drc,
                             layout_max_cells=max_cells, scheduler=args.scheduler)
        if not args.quiet:
            print(text)
        return 0
    if args.train_episodes < 1:
        raise UserError(f"--train-episodes {args.train_episodes}: expected at least 1")
    if not 0 <= args.train_seed < 2**32:
        raise UserError(f"--train-seed {args.train_seed}: expected 0 to {2**32 - 1}")
    for flag, value in (("--learn-episodes", args.learn_episodes), ("--dynamic-episodes", args.dynamic_episodes)):
        if not 0 <= value < 2**32:
            raise UserError(f"{flag} {value}: expected 0 (skip) to {2**32 - 1}")
    if not 8 <= args.learn_runs <= MAX_RUNS:
        raise UserError(f"--learn-runs {args.learn_runs}: expected 8..{MAX_RUNS} (runs of the eight learners)")
    RunConfig.make(args.episodes, args.max_steps)  # refuse bad values before any work
    start = parse_start(args.start) if args.start else None
    user_run = None
    if args.epsilon is not None or args.seed is not None or args.slippery:
        user_run = RunConfig.make(args.episodes, args.max_steps, args.epsilon or 0,
                                  1 if args.seed is None else args.seed, args.slippery)
    config = FlowConfig(map_name=args.map, start=start, qtable=args.qtable, qtable_order=args.qtable_order,
                        outdir=args.out, fpga=fpga, liberty=args.liberty, train_episodes=args.train_episodes,
                        train_seed=args.train_seed, sim_episodes=args.episodes, max_steps=args.max_steps,
                        user_run=user_run, learn_episodes=args.learn_episodes,
                        dynamic_episodes=args.dynamic_episodes, learn_runs=args.learn_runs, layout=args.layout,
                        allow_drc=args.allow_drc, ecc=args.ecc)
    with quiet(args.quiet):
        rep = run_flow(config)
    out = Path(args.out) if args.out else Path("build") / build_name(args.map)
    if not args.quiet:
        print(summary(rep, out))
    return 0
