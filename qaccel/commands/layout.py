"""``qaccel layout``: from the synthesised netlist to a checked chip layout (placement, routing,
DRC, LVS, parasitics, post-route timing, power, a picture) into build/NAME/layout/
(``report.md``, ``metrics.json``, ``layout.png``, ``report.json``); ``--learn``: the learner."""

from pathlib import Path

from ..errors import UserError
from ..learnconfig import DEFAULT_Q_BITS, LearnConfig
from ..maps import build_name
from ..pack import pack
from ..runconfig import DEFAULT_COUNTER_BITS, RunConfig
from ..tools import quiet
from .common import add_map, add_qtable, add_quiet, get_map, get_qtable, int_arg

HELP = ("place, route and check the accelerator's netlist (qflow, magic, netgen, OpenSTA): DRC, LVS, "
        "post-route Fmax, power, layout.png (build/NAME/layout/); --learn: the on-chip learner")

FLAGS = {"episodes": "--power-episodes"}

#: Episodes of the power run: the inference run (the flow's slippery check) and the learner's.
POWER_EPISODES, LEARN_POWER_EPISODES = 200, 30
#: Seed of the slippery power run (the flow's).
POWER_SEED = 2022
#: Default --stage-timeout (s).
STAGE_TIMEOUT = 3600


def add_arguments(p):
    add_map(p)
    add_qtable(p, required=False)
    p.add_argument("--learn", action="store_true", help="lay out the on-chip learner (qlearner_top) instead")
    p.add_argument("--density", type=float, default=None,
                   help="placement density 0.3..0.95 (qflow initial_density; default 0.7, docs/choices.md)")
    p.add_argument("--power-episodes", type=int_arg, default=None,
                   help=f"episodes of the gate-level power run (default {POWER_EPISODES}, with --learn "
                        f"{LEARN_POWER_EPISODES}); 0 skips power")
    p.add_argument("--stage-timeout", type=int_arg, default=STAGE_TIMEOUT, metavar="SECONDS",
                   help=f"longest time a tool stage (placement, routing, magic, LVS, STA) may take before the "
                        f"layout stops with an error (default {STAGE_TIMEOUT}; the learner's routing needs more)")
    p.add_argument("--allow-drc", action="store_true", help="write the report and exit 0 even with DRC/LVS errors")
    p.add_argument("-o", "--out", metavar="DIR", help="output directory (default build/NAME/layout, "
                                                      "with --learn build/NAME/layout_learn)")
    add_quiet(p)


def _outdir(args):
    out = Path(args.out or Path("build") / build_name(args.map) / ("layout_learn" if args.learn else "layout"))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"-o {out}: cannot create the output directory ({err.strerror})") from None
    if not out.is_dir():
        raise UserError(f"-o {out}: not a directory")
    return out


def _table(args, grid):
    """The Q-table of the power run: --qtable, thesis Fig 3.9 on thesis4x4, else a trained one."""
    from ..qtable import from_gymnasium
    from qaccel import thesis
    if args.qtable:
        return get_qtable(args, grid), f"the table {args.qtable}"
    if grid.name == "thesis4x4" and tuple(grid.start) == (0, 0):
        return from_gymnasium(thesis.FIG_3_9_GYM), "the thesis's Fig 3.9 table"
    from sw.train import TrainConfig, train
    return train(grid, TrainConfig(episodes=10000, seed=0, slippery=True)).q, "a table trained here (10,000 episodes)"


def inference(args, grid, out):
    """Synthesis and the power run of the inference accelerator."""
    from qaccel.flow.run import FLOW_SEED
    from ..layout import gaterun
    from ..synth import synthesize
    from qaccel.backends.verilog import TOP, build_top
    q, source = _table(args, grid)
    episodes = POWER_EPISODES if args.power_episodes is None else args.power_episodes
    widths = RunConfig.make(1, 1, episode_bits=DEFAULT_COUNTER_BITS, step_bits=DEFAULT_COUNTER_BITS)
    run = RunConfig.make(max(episodes, 1), 100, seed=FLOW_SEED, slippery=True, episode_bits=widths.episode_bits,
                         step_bits=widths.step_bits)
    image = pack(grid, q)
    synth = synthesize(build_top(image, widths), TOP, out / "synth")
    what = f"{grid.name}, {source}, slippery, seed {FLOW_SEED}"

    def gate(netlist, workdir):
        return gaterun.inference_run(image, grid, q, run, netlist, workdir, what)

    return synth, gate if episodes else None


def learner(args, grid, out):
    """Synthesis and the power run of the learner (a slippery learning run from a zero table)."""
    from ..layout import gaterun
    from qaccel.flow.learn import LEARN_SEED, synthesize_learner
    if args.qtable:
        raise UserError("--qtable: not used with --learn (the learner starts from a zero table)")
    episodes = LEARN_POWER_EPISODES if args.power_episodes is None else args.power_episodes
    bits = dict(episode_bits=DEFAULT_COUNTER_BITS, step_bits=DEFAULT_COUNTER_BITS)
    synth = synthesize_learner(grid, LearnConfig.make(1, 1, q_bits=DEFAULT_Q_BITS, **bits), out / "synth")
    cfg = LearnConfig.make(max(episodes, 1), None, slippery=True, seed=LEARN_SEED, grid=grid, **bits)
    what = f"{grid.name}, on-chip Q-learning from a zero table (thesis Table 3.4), slippery, seed {LEARN_SEED}"

    def gate(netlist, workdir):
        return gaterun.learner_run(grid, cfg, netlist, workdir, what)

    return synth, gate if episodes else None


def run(args):
    from ..layout import layout_design
    from ..layout.outputs import write_outputs
    from ..layout.qflow import DEFAULT_DENSITY
    from ..layout.result import LayoutCheckFailed, layout_problems
    grid = get_map(args)
    if args.density is not None and not 0.3 <= args.density <= 0.95:
        raise UserError(f"--density {args.density}: expected 0.3 to 0.95")
    if args.stage_timeout < 1:
        raise UserError(f"--stage-timeout {args.stage_timeout}: expected at least 1 (seconds)")
    if args.power_episodes is not None and args.power_episodes < 0:
        raise UserError(f"--power-episodes {args.power_episodes}: expected 0 (no power) or more")
    if args.learn:
        LearnConfig.make(max(args.power_episodes or 1, 1), None, grid=grid, episode_bits=DEFAULT_COUNTER_BITS,
                         step_bits=DEFAULT_COUNTER_BITS)
    else:
        RunConfig.make(max(args.power_episodes or 1, 1), 100, episode_bits=DEFAULT_COUNTER_BITS,
                       step_bits=DEFAULT_COUNTER_BITS)
        if args.qtable:
            get_qtable(args, grid)  # a bad table is refused before any work
    out = _outdir(args)
    with quiet(args.quiet):
        synth, gate = (learner if args.learn else inference)(args, grid, out)
        res = layout_design(synth, out, gate_run=gate,
                            density=DEFAULT_DENSITY if args.density is None else args.density,
                            timeout=args.stage_timeout)
    kind = "on-chip learner" if args.learn else "inference accelerator"
    title = f"qaccel layout: {grid.name} ({grid.rows}x{grid.cols}), {kind} {res.top}, OSU018 180 nm"
    write_outputs(res, title)
    if not args.quiet:
        print_summary(res, title, out)
    problems = layout_problems(res)
    if problems and not args.allow_drc:
        raise LayoutCheckFailed("; ".join(problems) + f" (see {out / 'report.md'}; --allow-drc to accept)")
    return 0


def print_summary(res, title, out):
    """The layout's figures and the files written."""
    print(f"{title}\ndie {res.die_area_um2:,.0f} um2, core {res.core_area_um2:,.0f} um2, utilisation "
          f"{100 * res.utilization:.1f}%, wire {res.wirelength_um / 1e3:.2f} mm; DRC {res.drc.errors}, "
          f"LVS {res.lvs.errors}; Fmax {res.pre_route_fmax_mhz} MHz pre-route, {res.post_route.fmax_mhz} MHz "
          "post-route")
    for p in res.power:
        print(f"power at {p.clock_mhz:g} MHz: {p.total_mw:.3f} mW (internal {p.internal_mw:.3f}, switching "
              f"{p.switching_mw:.3f}, leakage {p.leakage_mw:.2e}), {p.energy_per_step_pj:.1f} pJ/step")
    print(f"wrote {out / 'report.md'}, {out / 'metrics.json'} and {out / 'layout.png'} ({res.seconds.total:.0f} s)")

