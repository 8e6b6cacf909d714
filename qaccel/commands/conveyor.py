"""``qaccel conveyor``: the conveyor case (docs/spec.md section 13): the arm and the part learn together over
several seeds; write the success curve (curve.json, curve.png), a GIF of a learned catch and its text
(catch.gif, catch.txt) into -o DIR; with ``--synth`` the accelerator's synthesis into DIR/synth."""

import json
from pathlib import Path

from ..errors import UserError
from .common import add_quiet, float_arg, int_arg

HELP = "learn the conveyor case (a moving target, docs/spec.md section 13): success curve and a GIF"

#: The flag of each ConveyorConfig.make argument whose flag is not ``--name`` (qaccel.cli re-words a FieldError).
FLAGS = {"alpha_arm": "--alpha-arm", "alpha_part": "--alpha-part", "gamma_arm": "--gamma", "gamma_part": "--gamma",
         "rewards.step": "--reward-step", "rewards.catch": "--reward-catch", "rewards.caught": "--reward-caught",
         "rewards.reach": "--reward-reach", "rewards.obstacle": "--reward-obstacle",
         "worker_rows": "--worker-box", "worker_cols": "--worker-box", "obstacles": "--obstacles",
         "rows": "--rows", "cols": "--cols"}

#: The --backend choices: the fixed-point model and the accelerator's three simulators (docs/spec.md 13.7).
BACKENDS = ("model", "amaranth", "iverilog", "verilator")

#: Worker cells tried for the GIF and catch.txt with each seed's tables (numpy seeds 0..GIF_TRIES-1 of the env's
#: draw): the shortest catch is shown.
GIF_TRIES = 20


def add_arguments(p):
    from sw.conveyor import SEED_ALPHA_ARM, SEED_ALPHA_PART, SEED_GAMMA

    p.add_argument("-o", "--out", metavar="DIR", default="build/conveyor",
                   help="output folder for curve.json, curve.png, catch.gif and catch.txt (default build/conveyor)")
    p.add_argument("--episodes", metavar="N", type=int_arg, default=200, help="episodes a seed (default 200, Table 3)")
    p.add_argument("--seeds", metavar="K", type=int_arg, default=10, help="seeds to run, S..S+K-1 (default 10)")
    p.add_argument("--seed", metavar="S", type=int_arg, default=1, help="first seed (default 1)")
    p.add_argument("--model", choices=("float", "fixed"), default=None,
                   help="float: the float reference (sw/conveyor_env.py, default); fixed: the fixed-point model")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="run the fixed-point run on: model (sw/conveyor.py, as --model fixed) or the accelerator "
                        "(gateware/learn/conveyor.py) in amaranth.sim, Icarus or Verilator, checked against the "
                        "model (exit 1 naming the first difference); default: --model's")
    p.add_argument("--synth", action="store_true",
                   help="also synthesise the accelerator of this configuration (Yosys, OSU018, OpenSTA) into "
                        "DIR/synth: report.md, metrics.json; its tables are flip-flops, so give --view (on the seed's "
                        "grid 1: a minute, 2: ten; larger tables are refused)")
    p.add_argument("--liberty", metavar="FILE", help="--synth: liberty file (default OSU018 from qflow-tech-osu018)")
    p.add_argument("--json", action="store_true",
                   help="print the records and the tables of every seed (and the success curve) as JSON")
    p.add_argument("--rows", metavar="R", type=int_arg, default=None, help="grid rows (default 10, or the map's)")
    p.add_argument("--cols", metavar="C", type=int_arg, default=None, help="grid columns (default 10, or the map's)")
    p.add_argument("--obstacles", metavar="none|seed|MAPFILE", default="none",
                   help="none (the seed's, default), seed (its commented-out five cells) or a map file: O an "
                        "obstacle, S/T/F free; the map's size is the grid's")
    p.add_argument("--worker-box", metavar="R,C", default=None,
                   help="the worker is drawn in rows 0..R-1, columns 0..C-1 (default the seed's 9,9, clipped)")
    p.add_argument("--view", metavar="V", type=int_arg, default=None,
                   help="clamp each state offset to -V..V (default: none, the seed's full offsets)")
    p.add_argument("--max-moves", metavar="M", type=int_arg, default=100, help="move budget (default 100)")
    p.add_argument("--alpha-arm", metavar="A", type=float_arg, default=SEED_ALPHA_ARM,
                   help=f"the arm's learning rate (default {SEED_ALPHA_ARM})")
    p.add_argument("--alpha-part", metavar="A", type=float_arg, default=SEED_ALPHA_PART,
                   help=f"the part's learning rate (default {SEED_ALPHA_PART})")
    p.add_argument("--gamma", metavar="G", type=float_arg, default=SEED_GAMMA, help=f"discount, both (default {SEED_GAMMA})")
    p.add_argument("--epsilon-start", metavar="P", type=float_arg, default=None,
                   help="epsilon of the first episode (default 0.99: the seed's 1.0 decayed once)")
    p.add_argument("--epsilon-decay", metavar="D", type=float_arg, default=None, help="per episode (default 0.99)")
    p.add_argument("--epsilon-min", metavar="P", type=float_arg, default=None, help="floor (default 0.05)")
    for name, default in (("step", -1), ("catch", 50), ("caught", -20), ("reach", 50), ("obstacle", -20)):
        p.add_argument(f"--reward-{name}", metavar="X", type=float_arg, default=float(default),
                       help=f"reward: {name} (default {default}, docs/spec.md 13.3)")
    p.add_argument("--q-bits", metavar="W", type=int_arg, default=16, help="fixed point: value width (default 16)")
    p.add_argument("--q-frac", metavar="F", type=int_arg, default=None,
                   help="fixed point: fraction bits (default the largest the rewards allow)")
    add_quiet(p)


def _box(text):
    try:
        r, c = (int(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"--worker-box {text!r}: expected two integers R,C (rows, columns)") from None
    return r, c


def config_kwargs(args):
    """The :meth:`sw.conveyor.ConveyorConfig.make` keyword arguments of the options (seed ``--seed``)."""
    from sw.conveyor import (SEED_COLS, SEED_EPSILON_DECAY, SEED_EPSILON_MIN, SEED_EPSILON_START, SEED_OBSTACLES,
                             SEED_ROWS, ConveyorRewards, parse_obstacles)

    rows, cols, obstacles = args.rows, args.cols, ()
    if args.obstacles == "seed":
        obstacles = SEED_OBSTACLES
    elif args.obstacles != "none":
        path = Path(args.obstacles)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise UserError(f"--obstacles {args.obstacles}: cannot read it ({getattr(err, 'strerror', None) or err}); "
                            f"expected none, seed or a map file") from None
        mrows, mcols, obstacles = parse_obstacles(text, str(path))
        for flag, given, have in (("--rows", rows, mrows), ("--cols", cols, mcols)):
            if given is not None and given != have:
                raise UserError(f"{flag} {given}: the map {path} has {have}; give the map's size or leave it out")
        rows, cols = mrows, mcols
    wr, wc = _box(args.worker_box) if args.worker_box else (None, None)
    rewards = ConveyorRewards(step=args.reward_step, catch=args.reward_catch, caught=args.reward_caught,
                              reach=args.reward_reach, obstacle=args.reward_obstacle)
    return dict(
        episodes=args.episodes, rows=SEED_ROWS if rows is None else rows, cols=SEED_COLS if cols is None else cols,
        obstacles=obstacles, worker_rows=wr, worker_cols=wc, view=args.view, max_moves=args.max_moves,
        alpha_arm=args.alpha_arm, alpha_part=args.alpha_part, gamma_arm=args.gamma, gamma_part=args.gamma,
        epsilon_start=SEED_EPSILON_START if args.epsilon_start is None else args.epsilon_start,
        epsilon_decay=SEED_EPSILON_DECAY if args.epsilon_decay is None else args.epsilon_decay,
        epsilon_min=SEED_EPSILON_MIN if args.epsilon_min is None else args.epsilon_min,
        rewards=rewards, q_bits=args.q_bits, q_frac=args.q_frac, seed=args.seed)


def run(args):
    from sw.conveyor import ConveyorConfig

    if args.backend is not None and args.model == "float":
        raise UserError(f"--model float: --backend {args.backend} runs the fixed-point run (docs/spec.md 13.7); "
                        f"leave --model out or give --model fixed")
    model = args.model or ("fixed" if args.backend else "float")
    kwargs = config_kwargs(args)
    cfg, rewards = ConveyorConfig.make(**kwargs), kwargs["rewards"]  # checks every number (exit 2 naming it)
    if not 1 <= args.seeds <= 1000:
        raise UserError(f"--seeds {args.seeds}: expected an integer 1..1000")
    if args.seed + args.seeds - 1 > 0xFFFF_FFFF:
        raise UserError(f"--seed {args.seed}: expected the seeds S..S+K-1 to be at most 4294967295")
    check_synth_args(args, cfg)       # before the run: exit 2 naming --view
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"-o {args.out}: cannot create the folder ({err.strerror or err})") from None

    import dataclasses

    from sw.conveyor import learn_conveyor
    from qaccel.pictures.conveyor import curve_figure
    from sw.conveyor_env import curve_summary, greedy_frames, success_curves, train_conveyor, write_gif
    from qaccel.pictures.conveyor_text import catch_text

    seeds = list(range(args.seed, args.seed + args.seeds))
    cycles = None
    if model == "float":
        runs = [train_conveyor(cfg, rewards, args.episodes, args.alpha_arm, args.alpha_part, args.gamma,
                               kwargs["epsilon_start"], kwargs["epsilon_decay"], kwargs["epsilon_min"], seed=s)
                for s in seeds]
        tables = [(r.q_arm, r.q_part) for r in runs]
    else:
        configs = [ConveyorConfig.make(**{**kwargs, "seed": s}) for s in seeds]
        runs = [learn_conveyor(c) for c in configs]
        if args.backend not in (None, "model"):
            runs, cycles = on_accelerator(args.backend, configs, runs, out)
        scale = 2.0 ** cfg.arm.q_frac
        tables = [(r.q_arm / scale, r.q_part / scale) for r in runs]
    summary = curve_summary(success_curves(runs))
    label = "float reference" if model == "float" else f"fixed point W={cfg.arm.q_bits} F={cfg.arm.q_frac}"
    title = (f"conveyor {cfg.rows}x{cfg.cols}, {len(cfg.obstacles)} obstacles, {label}: success over "
             f"{len(seeds)} seeds")
    shown, outcome, states = learned_catch(cfg, tables, rewards)
    frames, _ = greedy_frames(cfg, *tables[shown], worker=states[0][2], rewards=rewards)
    doc = {"model": model, "backend": args.backend or model, "seeds": seeds, "config": {
        "rows": cfg.rows, "cols": cfg.cols, "obstacles": [list(c) for c in cfg.obstacles],
        "worker_box": [cfg.worker_rows, cfg.worker_cols], "view": cfg.view, "max_moves": cfg.max_moves,
        "episodes": cfg.episodes, "rewards": dataclasses.asdict(rewards),
        "alpha_arm": args.alpha_arm, "alpha_part": args.alpha_part, "gamma": args.gamma,
        "arm": cfg.arm.as_dict(), "part": cfg.part.as_dict()},
        "success": summary, "gif_outcome": outcome,
        "outcomes": [dict(zip(("caught", "reached", "out of moves"),
                              [sum(r.outcome == o for r in run.records) for o in ("caught", "reached", "out of moves")]))
                     for run in runs]}
    if model == "fixed":
        doc["saturated"] = [bool(r.saturated) for r in runs]
    if cycles is not None:
        doc["cycles"] = cycles
    try:
        (out / "curve.json").write_text(json.dumps(doc, indent=1) + "\n")
        curve_figure(summary, out / "curve.png", title)
        write_gif(frames, out / "catch.gif")
        (out / "catch.txt").write_text(catch_text(cfg, states, outcome, f"qaccel conveyor {cfg.rows}x{cfg.cols}"
                                                  f"{'' if cfg.view is None else f' --view {cfg.view}'} ({label}): "
                                                  f"seed {seeds[shown]}'s tables, greedy"))
    except OSError as err:
        raise UserError(f"-o {args.out}: cannot write {err.filename or ''}: {err.strerror or err}") from None
    if args.json:
        print(json.dumps({**doc, "runs": [run_json(s, r, model) for s, r in zip(seeds, runs)]}))
    elif not args.quiet:
        print(f"conveyor {cfg.rows}x{cfg.cols} ({label}), {len(seeds)} seeds of {cfg.episodes} episodes:")
        for at in summary["at"]:
            seed = "" if at["seed_thesis"] is None else f"   (seed thesis {100 * at['seed_thesis']:.0f} %)"
            if at["episodes"] in (50, 200) or args.episodes < 50:
                print(f"  success after {at['episodes']:>4} episodes: {100 * at['mean']:5.1f} % "
                      f"+- {100 * at['std']:.1f} (least {100 * at['min']:.0f}, most {100 * at['max']:.0f}){seed}")
        if not any(at["episodes"] in (50, 200) for at in summary["at"]):
            last = summary["mean"][-1]
            print(f"  success after {cfg.episodes} episodes: {100 * last:.1f} % (the seed's figures are at 50 and 200)")
        if cycles is not None:
            print(f"  accelerator ({args.backend}): equal to the model on every seed, {cycles} cycles "
                  f"(docs/spec.md 13.7)")
        print(f"  greedy episode in catch.gif and catch.txt (seed {seeds[shown]}'s tables): {outcome} after "
              f"{states[-1][3]} moves")
        print(f"wrote {out / 'curve.json'}, {out / 'curve.png'}, {out / 'catch.gif'}, {out / 'catch.txt'}")
    if args.synth:
        synth(args, cfg, out / "synth", cycles)
    return 0


def check_synth_args(args, cfg):
    """``--synth`` and ``--liberty`` checked before the run (a design too big for flip-flops names --view)."""
    if args.synth:
        from qaccel.flow.conveyor import check_synth_size
        check_synth_size(cfg)
    elif args.liberty:
        raise UserError(f"--liberty {args.liberty}: only with --synth")
    if args.liberty and not Path(args.liberty).is_file():
        raise UserError(f"--liberty {args.liberty}: no such file")


def learned_catch(cfg, tables, rewards):
    """``(i, outcome, states)`` of the greedy episode shown (:func:`sw.conveyor_env.greedy_episode`) of
    ``tables[i]`` (one (arm, part) pair a seed): the shortest catch over every pair and the env's worker
    draws with numpy seeds 0..GIF_TRIES-1 (the first on a tie), else the first pair's first episode."""
    from sw.conveyor_env import greedy_episode

    best = None
    for i, pair in enumerate(tables):
        for k in range(GIF_TRIES):
            states, outcome = greedy_episode(cfg, *pair, seed=k, rewards=rewards)
            if best is None or (outcome == "caught" and (best[1] != "caught" or len(states) < len(best[2]))):
                best = (i, outcome, states)
    return best


def synth(args, cfg, outdir, cycles):
    """``--synth``: synthesise ``cfg``'s accelerator into ``outdir`` and print its cell area, flip-flops
    and Fmax (with ``cycles``, the accelerator run's cycles a seed, the time at that Fmax)."""
    from qaccel.flow.conveyor import describe, synthesize_conveyor
    from qaccel.tools import quiet

    with quiet(args.quiet or args.json):
        rep = synthesize_conveyor(cfg, outdir, liberty=args.liberty)
    if args.quiet or args.json:
        return rep
    a, t = rep.asic, rep.timing
    print(f"synthesis: {describe(cfg)}")
    print(f"  cell area {a.total_um2:,.0f} um2 ({a.total_mm2:.3f} mm2, OSU018), {a.total_flip_flops:,} flip-flops, "
          f"{a.total_cells:,} cells; " + (f"Fmax {t.fmax_mhz:.1f} MHz ({t.critical_path})" if t.fmax_mhz
                                         else f"timing: {t.note}") + f"; {rep.seconds.total:.0f} s")
    if cycles and t.fmax_mhz:
        print(f"  the run at that Fmax: {cycles[0]:,} cycles = {cycles[0] / t.fmax_mhz:,.0f} us a seed "
              f"({sum(cycles) / len(cycles):,.0f} cycles on average)")
    print(f"wrote {outdir / 'report.md'}, {outdir / 'metrics.json'}")
    return rep


def on_accelerator(backend, configs, expected, out):
    """Run every config on the accelerator's ``backend`` (docs/spec.md 13.7): ``(results, cycles per seed)``;
    a result that differs from the model's (``expected``) is exit 1 naming the first difference."""
    if backend == "amaranth":
        from qaccel.backends.amaranth.conveyor import learn_conveyor_amaranth as learn
    elif backend == "iverilog":
        from qaccel.backends.iverilog.conveyor import learn_conveyor_iverilog as learn
    else:
        from functools import partial

        from qaccel.backends.verilator.conveyor import learn_conveyor_verilator
        learn = partial(learn_conveyor_verilator, cache=out / "verilator-cache")
    results, cycles = [], []
    for c, ref in zip(configs, expected):
        res, n = learn(c)
        diff = first_difference(res, ref)
        if diff:
            raise RuntimeError(f"--backend {backend}, seed {c.seed}: the accelerator differs from the model: "
                               f"{diff}")   # qaccel.cli: exit 1
        results.append(res)
        cycles.append(n)
    return results, cycles


def first_difference(res, ref):
    """Text of the first difference between two :class:`sw.conveyor.ConveyorResult`\\ s, or None."""
    import numpy as np

    for got, want in zip(res.records, ref.records):
        if got != want:
            field = next(f for f in ("outcome", "moves", "worker", "arm_return", "part_return")
                         if getattr(got, f) != getattr(want, f))
            return f"episode {want.episode} {field} {getattr(got, field)!r}, the model's {getattr(want, field)!r}"
    if len(res.records) != len(ref.records):
        return f"{len(res.records)} records, the model's {len(ref.records)}"
    for name in ("q_arm", "q_part"):
        got, want = getattr(res, name), getattr(ref, name)
        bad = np.argwhere(got != want)
        if len(bad):
            s, a = (int(v) for v in bad[0])
            return f"{name}[{s}][{a}] {int(got[s, a])}, the model's {int(want[s, a])}"
    if bool(res.saturated) != bool(ref.saturated):
        return f"saturated {bool(res.saturated)}, the model's {bool(ref.saturated)}"
    return None


def run_json(seed, run, model):
    """One seed's run as JSON: its records and tables (integers at F in fixed point, floats otherwise)."""
    def num(v):
        return int(v) if model == "fixed" else float(v)
    return {"seed": seed,
            "records": [{"episode": r.episode, "outcome": r.outcome, "moves": r.moves, "worker": list(r.worker),
                         "arm_return": num(r.arm_return), "part_return": num(r.part_return)} for r in run.records],
            "q_arm": [[num(v) for v in row] for row in run.q_arm],
            "q_part": [[num(v) for v in row] for row in run.q_part]}
