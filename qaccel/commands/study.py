"""``qaccel study``: episodes to convergence over many learning runs (docs/spec.md section 12).

``study alpha|gamma|epsilon-decay`` sweeps one learning parameter on a map, ``study obstacles``
the density of walls on random maps, ``study transfer`` learns on a second map from the first map's
table against from zero. Every (value, seed) is one run (:mod:`qaccel.runs.study`) on the executor;
``-o DIR`` gets ``study.json``, ``metrics.json``, ``report.md`` and ``study.png``.
"""

import argparse
import json
import sys
from pathlib import Path

from qaccel.backends.registry import names
from ..errors import UserError
from ..learnconfig import TIES
from ..maps import STARTS, parse_start
from ..pictures.study_text import study_chart
from ..rewards import PRESETS
from ..tools import quiet
from .common import add_map, add_quiet, float_arg, get_map, int_arg, rewards_from
from .learn import FLAGS as LEARN_FLAGS

HELP = "episodes to convergence over many learning runs: a parameter sweep, wall density, transfer"

FLAGS = {**LEARN_FLAGS, "alpha": "--values", "alpha_q": "--values"}
#: The subcommands sweeping a LearnConfig.make parameter (qaccel.runs.study.PARAMETERS; that module loads
#: dask, so only when a study runs).
SWEEPS = ("alpha", "gamma", "epsilon-decay")


def float_list(text):
    """A comma-separated list of numbers (an empty text is an empty list)."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _common(p, swept=None):
    """The options every subcommand shares: the learning run's (but ``swept``), the study's, output."""
    p.add_argument("--seeds", type=int_arg, default=4, help="runs per point, seeded 1..N (default 4)")
    p.add_argument("--episodes", type=int_arg, required=True, metavar="N", help="episodes of every run")
    p.add_argument("--every", type=int_arg, default=50, metavar="K",
                   help="a checkpoint every K episodes; K must divide --episodes (default 50)")
    p.add_argument("--optimal", type=float_arg, default=1.0, metavar="F",
                   help="policy convergence: this fraction of optimal starts, at every later checkpoint "
                        "(default 1.0)")
    p.add_argument("--q-tol", type=float_arg, default=0.01, metavar="X",
                   help="value convergence: every later largest |Q change| between checkpoints below X "
                        "reward units (default 0.01)")
    p.add_argument("--max-steps", type=int_arg, default=None, metavar="L", help="step limit of an episode")
    for flag, what in (("alpha", "learning rate (default 0.1)"), ("gamma", "discount (default 0.99)"),
                       ("epsilon-start", "exploration of episode 0 (default 1.0)"),
                       ("epsilon-decay", "epsilon multiplier per episode (default 0.995)"),
                       ("epsilon-min", "epsilon floor (default 0.01)")):
        if flag != swept:
            p.add_argument(f"--{flag}", type=float_arg, default=None, help=what)
    p.add_argument("--rewards", choices=tuple(PRESETS), default="thesis", help="reward preset (default thesis)")
    for name in ("step", "obstacle", "goal", "wall"):
        p.add_argument(f"--reward-{name}", type=float_arg, default=None, metavar="X",
                       help=f"the {name} reward (overrides the preset)")
    p.add_argument("--ties", choices=TIES, default="lowest", help="a greedy tie (default lowest)")
    p.add_argument("--starts", choices=STARTS, default="random",
                   help="random: exploring starts (default); fixed: every episode from the map's start")
    p.add_argument("--backend", choices=[n for n in names("learn") if n != "gate"], default="model",
                   help="default: model")
    p.add_argument("--agents", type=int_arg, default=1, metavar="N",
                   help="8: the sweep's runs (every value, seed and checkpoint) as one job of the "
                        "eight-learner top (docs/spec.md 12.2; sweeps only); default 1")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="a running Dask scheduler (tcp://host:8786); default: a local cluster, a worker a core")
    p.add_argument("-o", "--out", metavar="DIR", default=None,
                   help="write study.json, metrics.json, report.md, study.png here (default build/study_SUBCOMMAND)")
    p.add_argument("--json", action="store_true", help="print the study's JSON")
    add_quiet(p)


def add_arguments(p):
    sub = p.add_subparsers(dest="study", metavar="SUBCOMMAND", parser_class=type(p))
    sub.required = True
    for name in SWEEPS:
        s = sub.add_parser(name, help=f"sweep {name} on a map")
        add_map(s)
        s.add_argument("--values", type=float_list, required=True, help="increasing values, comma-separated")
        _common(s, swept=name)
    s = sub.add_parser("obstacles", help="random wall maps of increasing density")
    s.add_argument("--size", type=int_arg, default=8, help="rows = columns of the maps (default 8)")
    s.add_argument("--densities", type=float_list, default=[0.0, 0.1, 0.2, 0.3],
                   help="increasing wall densities in [0, 1) (default 0,0.1,0.2,0.3)")
    _common(s)
    s = sub.add_parser("transfer", help="learn on a second map from the first map's table, against from zero")
    add_map(s)
    to = s.add_mutually_exclusive_group(required=True)
    to.add_argument("--to", metavar="NAME_OR_FILE", help="the second map (same size)")
    to.add_argument("--move-goal", metavar="A,B", help="the second map: the first with its goal moved to (A, B)")
    _common(s)


def learn_options(args):
    """The LearnConfig.make keywords of the parsed options (but the seed and the swept parameter)."""
    given = {k: getattr(args, k, None) for k in ("alpha", "gamma", "epsilon_start", "epsilon_decay", "epsilon_min")}
    return {"episodes": args.episodes, "max_steps": args.max_steps, "rewards": rewards_from(args),
            "starts": args.starts, "ties": args.ties, **{k: v for k, v in given.items() if v is not None}}


def compute(args):
    """The study's JSON object of the parsed options."""
    from qaccel.runs import study as runs

    opts = dict(learn=learn_options(args), every=args.every, backend=args.backend, optimal=args.optimal,
                q_tol=args.q_tol, scheduler=args.scheduler, progress=not args.quiet)
    if not 0 <= args.optimal <= 1:
        raise UserError(f"--optimal {args.optimal}: expected a fraction 0..1")
    runs.check_agents(args.study, args.agents)
    if args.study == "obstacles":
        if not 2 <= args.size <= 256:
            raise UserError(f"--size {args.size}: expected 2..256")
        return runs.obstacles(args.size, args.densities, seeds=args.seeds, **opts)
    grid = get_map(args)
    if args.study == "transfer":
        if args.to:
            target = get_map(argparse.Namespace(**{**vars(args), "map": args.to}))
        else:
            target = runs.moved_goal(grid, parse_start(args.move_goal, "--move-goal"))
        return runs.transfer(grid, target, seeds=args.seeds, **opts)
    return runs.sweep(args.study, args.values, grid, seeds=args.seeds, agents=args.agents, **opts)


def _cell(s):
    if s["mean"] is None:
        return f"none of {s['runs']}", "-", "-"
    return f"{s['mean']:.1f} ({s['reached']}/{s['runs']})", str(s["min"]), str(s["max"])


def markdown(study):
    """``report.md`` of ``study`` (the JSON object): one table row a point, the mean (seeds converged),
    min and max of each measure; then ``study.png`` and the same points as a text chart."""
    lines = [f"# Study {study['study']}", "",
             f"Backend {study['backend']}, {study['episodes']} episodes a run, a checkpoint every "
             f"{study['every']}, seeds {', '.join(map(str, study['seeds']))}; policy converged: at least "
             f"{study['optimal']} of the starts optimal from that checkpoint on; values converged: every later "
             f"largest |Q change| below {study['q_tol']} (docs/spec.md section 12).", "",
             "| point | x | policy: mean (converged) | min | max | values: mean (converged) | min | max |",
             "|---|---|---|---|---|---|---|---|"]
    for p in study["points"]:
        x = p["x"] if isinstance(p["x"], int) else f"{p['x']:g}"
        lines.append(f"| {p['label']} | {x} | " + " | ".join(_cell(p["policy"]) + _cell(p["value"])) + " |")
    lines += ["", f"![study {study['study']}: episodes to convergence against x, error bars from the least to "
              "the most over the seeds](study.png)", "", "```", *study_chart(study), "```"]
    return "\n".join(lines) + "\n"


def run(args):
    """Run the study of ``args``; write study.json, metrics.json, report.md and study.png into ``-o``."""
    from qaccel.report.metrics import STUDY_POINTS, study_metrics, write_metrics

    out = Path(args.out or f"build/study_{args.study}")
    flag = "--densities" if args.study == "obstacles" else "--values"
    given = getattr(args, flag[2:], None) or []
    if len(given) > STUDY_POINTS:
        raise UserError(f"{flag}: {len(given)} values; expected at most {STUDY_POINTS} (a study's metrics.json "
                        f"names its points 0 .. {STUDY_POINTS - 1})")
    with quiet(args.quiet or args.json):
        study = compute(args)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "study.json").write_text(json.dumps(study, indent=1) + "\n")
        write_metrics(out / "metrics.json", study_metrics(study))
        (out / "report.md").write_text(markdown(study))
    except OSError as err:
        raise UserError(f"-o {out}: cannot write there ({err.strerror})") from None
    from qaccel.pictures.study import study_figure

    study_figure(study, out / "study.png")
    if args.json:
        print(json.dumps(study))
    elif not args.quiet:
        sys.stdout.write(markdown(study))
        print(f"wrote {out / 'study.json'}, {out / 'metrics.json'}, {out / 'report.md'}, {out / 'study.png'}")
    return 0
