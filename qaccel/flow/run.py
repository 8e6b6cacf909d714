"""The whole pipeline on one map: train, pack, simulate (model, amaranth, iverilog,
gate), Verilog, synthesis, timing, and the report.

:func:`run_flow` runs the flow's :data:`STEPS` (typed :class:`qaccel.flow.steps.Step` s, each
naming what it reads and writes, docs/architecture.md "The flow's steps"), writes everything into
``build/NAME/`` and returns a :class:`qaccel.report.flow.FlowReport` (also ``report.json``;
``report.md`` is its human-readable form, and ``metrics.json`` the steps' figures, see
:mod:`qaccel.report.flow` and :mod:`qaccel.report.metrics`). Data moves one way: the trainer is called as a
function, the map and table are packed once and that image goes to every
backend and to synthesis, and the gate-level runs use the netlist synthesised
here. Every hardware run is compared with the reference model; a difference is
recorded in the report, and after the report is written the flow raises
:class:`qaccel.runs.inference.BackendMismatch` (exit status 1) naming it.
"""

import time
from dataclasses import dataclass
from pathlib import Path

from qaccel.flow import learn as learn_flow
from qaccel.background import Background
from qaccel.flow.eight import synthesize_eight
from qaccel.flow.paths import JSON as PATHS_JSON, PICTURE as PATHS_PICTURE, step_paths
from qaccel.flow.steps import (FLOW_SEED, Step, coded, flow_runs, learns, run_steps, step_amaranth, step_dynamic,
                               step_ecc_costs, step_eight, step_faults, step_gate, step_image, step_iverilog, step_learner_pictures, step_learning,
                               step_model, step_pictures, step_pipelined, step_qtable, step_report, step_speed,
                               step_static, step_synthesis, step_thesis, step_two_agent, step_verilog, thesis_case)
from qaccel.errors import UserError
from qaccel.learnconfig import FLOW_RUNS
from qaccel.layout.outputs import layout_stage
from qaccel.layout.result import LayoutCheckFailed, layout_problems
from qaccel.maps import build_name, load_map
from qaccel.report.arch import static_metrics, variant_metrics
from qaccel.report.ecc import EccCosts, campaign_metrics
from qaccel.report.eight import eight_metrics
from qaccel.report.flow import flow_metrics, thesis_metrics
from qaccel.report.learn import dynamic_metrics, learning_metrics
from qaccel.report.metrics import metrics_from_synth, write_metrics
from qaccel.report.paths import paths_metrics
from qaccel.runconfig import RunConfig
from qaccel.runs.inference import BackendMismatch
from qaccel.tools import say


@dataclass(frozen=True)
class FlowConfig:
    """The options of :func:`run_flow` (those of ``qaccel flow``), with its defaults.

    map_name, start
        the map (:func:`qaccel.maps.load_map`) and its start (row, column); None: the map's own.
    qtable, qtable_order
        a ``.npy`` Q-table to use instead of training one (None: train), and its action order
        (``"qaccel"`` or ``"gymnasium"``).
    outdir
        the output folder (None: ``build/NAME``).
    fpga, liberty
        the FPGA devices to synthesise for (empty: none), and the liberty file (None: OSU018).
    train_episodes, train_seed
        the float trainer's slippery episodes and seed (thesis Table 3.4 hyperparameters).
    sim_episodes, max_steps, user_run
        episodes of the slippery and epsilon runs of every backend, the step limit of an episode,
        and a further :class:`~qaccel.runconfig.RunConfig` run on every backend (None: none).
    learn_episodes, dynamic_episodes, gate_learn_episodes, learn_eval_episodes
        thesis4x4 only: episodes on the learner (0 skips the on-chip learning sections), per run
        of the dynamic environment (0 skips it), on the learner's netlist (0 skips that check),
        and the learned table's slippery episodes on the inference hardware.
    learn_runs
        runs of the eight learners (8 to :data:`qaccel.learnconfig.MAX_RUNS`).
    layout, allow_drc
        also place, route and check the netlist into ``outdir/layout``; accept its DRC or LVS errors.
    ecc
        the memory code of every inference artefact (docs/spec.md section 10).
    """

    map_name: str = "thesis4x4"
    start: tuple | None = None
    qtable: str | None = None
    qtable_order: str = "qaccel"
    outdir: str | Path | None = None
    fpga: tuple = ("ice40-up5k", "ecp5-25k")
    liberty: str | None = None
    train_episodes: int = 10000
    train_seed: int = 0
    sim_episodes: int = 200
    max_steps: int = 100
    user_run: RunConfig | None = None
    learn_episodes: int = learn_flow.LEARN_EPISODES
    dynamic_episodes: int = learn_flow.DYNAMIC_EPISODES
    gate_learn_episodes: int = learn_flow.GATE_EPISODES
    learn_eval_episodes: int = learn_flow.EVAL_EPISODES
    layout: bool = False
    ecc: str = "none"
    allow_drc: bool = False
    learn_runs: int = FLOW_RUNS


def _output_dir(config):
    """``config.outdir`` (default ``build/NAME``), created."""
    outdir = Path(config.outdir or Path("build") / build_name(config.map_name))
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"flow: cannot create the output directory {outdir} ({err.strerror})") from None
    return outdir


def _check_results(report, problems, outdir, allow_drc):
    """Raise :class:`BackendMismatch` for the first hardware run that disagreed with the model,
    then :class:`LayoutCheckFailed` for layout problems unless ``allow_drc``."""
    diffs = report.differences()
    if diffs:
        where, diff = diffs[0]
        more = f" (and {len(diffs) - 1} more)" if len(diffs) > 1 else ""
        raise BackendMismatch(f"the reference model and the {where} disagree: {diff}{more}; "
                              f"see {outdir / 'report.md'}", report)
    if problems and not allow_drc:
        raise LayoutCheckFailed("layout: " + "; ".join(problems) + f" (see {outdir / 'layout/report.md'}; "
                                "--allow-drc to accept)")


def layout_figures(grid, q, image, synth, outdir, sim_episodes, max_steps, user_run, ecc="none"):
    """The layout stage (:func:`qaccel.layout.outputs.layout_stage`) on the flow's netlist, with the
    power of its slippery run; return the place-and-route metrics the flow does not have already."""
    say("layout: placement, routing, DRC, LVS, post-route timing, power (qflow, magic, netgen, OpenSTA) ...")
    runs, _ = flow_runs(sim_episodes, max_steps, user_run, ecc)
    res, m = layout_stage(synth, outdir / "layout", f"qaccel flow: {grid.name}, the layout of qaccel_top", grid, q,
                          image, runs["slippery"], f"{grid.name}, the flow's slippery run (seed {FLOW_SEED})")
    problems = layout_problems(res)
    if problems:
        say(f"layout: DRC {res.drc.errors} errors, LVS {res.lvs.errors} errors; see {outdir / 'layout/report.md'}")
    return {k: v for k, v in m.items() if k not in ("design__instance__count", "design__instance__area",
                                                    "qaccel__fmax__mhz")}, problems


@dataclass
class LearnerSyntheses:
    """The ``learner_syntheses`` step's result: the learner's and the eight-learner top's syntheses,
    running in the background (:class:`~qaccel.background.Background`)."""

    learner: object
    eight: object

    def cancel(self):
        self.learner.cancel()
        self.eight.cancel()


@dataclass
class LayoutFigures:
    """The ``layout`` step's result: its metrics (those the flow does not have already) and its problems."""

    metrics: dict
    problems: list


def step_learner_syntheses(i):
    """The syntheses of the learner and the eight-learner top, started in the background."""
    say("synthesis of the learner and of the eight-learner top (Yosys, OSU018, OpenSTA), in the background ...")
    cfg = learn_flow.learn_config(i.grid, i.config.learn_episodes)
    learner = Background(learn_flow.synthesize_learner, i.grid, cfg, i.outdir / "synth_learn",
                         liberty=i.config.liberty)
    cfg = learn_flow.learn_config(i.grid, i.config.learn_episodes)
    eight_synth = Background(synthesize_eight, i.grid, cfg, i.outdir / "synth_eight", liberty=i.config.liberty)
    return LearnerSyntheses(learner, eight_synth)


def step_layout(i):
    c = i.config
    m, problems = layout_figures(i.grid, i.qtable.q, i.image, i.synthesis, i.outdir, c.sim_episodes, c.max_steps,
                                 c.user_run, c.ecc)
    return LayoutFigures(m, problems)


#: The flow's steps, in the order they run (docs/architecture.md, "The flow's steps"); ``run_flow`` runs
#: them with :func:`qaccel.flow.steps.run_steps`.
STEPS = (
    Step("qtable", ("config", "grid", "outdir"), ("q.npy", "q.log.json", "q.curve.png", "q.path.png"),
         step_qtable, lambda r: {"qaccel__train__seconds": r.info.seconds} if r.info.source == "trained" else {}),
    Step("image", ("grid", "qtable", "outdir"), ("image/",), step_image),
    Step("learner_syntheses", ("config", "grid", "outdir"), ("synth_learn/", "synth_eight/"),
         step_learner_syntheses, when=lambda s: thesis_case(s) and bool(s["config"].learn_episodes),
         cancel=LearnerSyntheses.cancel),
    Step("model", ("config", "grid", "qtable"), (), step_model),
    Step("paths", ("grid", "qtable", "outdir"), (PATHS_JSON, PATHS_PICTURE), step_paths, paths_metrics),
    Step("amaranth", ("grid", "qtable", "image", "model"), (), step_amaranth,
         lambda r: {"qaccel__greedy__success": r.runs["greedy"].success,
                    "qaccel__slippery__success": r.runs["slippery"].success}),
    Step("verilog", ("image", "model", "outdir"), ("verilog/",), step_verilog),
    Step("iverilog", ("grid", "qtable", "image", "model", "outdir"), ("iverilog/",), step_iverilog),
    Step("synthesis", ("config", "image", "model", "outdir"), ("synth/",), step_synthesis, metrics_from_synth),
    Step("static", ("config", "image", "model", "outdir"), ("synth_static/",), step_static, static_metrics),
    Step("pipelined", ("config", "grid", "qtable", "image", "model", "outdir"), ("synth_pipelined/", "pipelined/"),
         step_pipelined, lambda r: variant_metrics("pipelined", r)),
    Step("two_agent", ("config", "grid", "qtable", "image", "model", "outdir"), ("synth_two_agent/", "two_agent/"),
         step_two_agent, lambda r: variant_metrics("two_agent", r)),
    Step("ecc_costs", ("config", "image", "model", "synthesis", "outdir"), ("synth_ecc_MODE/",), step_ecc_costs,
         EccCosts.metrics, when=coded),
    Step("gate", ("grid", "qtable", "image", "model", "synthesis", "outdir"), ("gate/",), step_gate),
    Step("faults", ("grid", "qtable", "image", "outdir"), ("faults/",), step_faults, campaign_metrics, when=coded),
    Step("thesis", ("config", "outdir"), ("thesis_fig39/",), step_thesis, thesis_metrics, when=thesis_case),
    Step("learning", ("config", "grid", "qtable", "learner_syntheses", "outdir"),
         ("learn/", "learn.npy", "learn.curve.png"), step_learning, lambda r: learning_metrics(r.section),
         when=lambda s: s["learner_syntheses"] is not None),
    Step("eight", ("config", "grid", "learning", "learner_syntheses", "outdir"), ("eight/", "eight.npy"),
         step_eight, eight_metrics, when=learns),
    Step("dynamic", ("config", "learning", "outdir"), ("dynamic/", "dynamic.curve.png"), step_dynamic,
         dynamic_metrics, when=lambda s: learns(s) and bool(s["config"].dynamic_episodes)),
    Step("pictures", ("config", "grid", "qtable", "image", "outdir"), ("pictures/", "q.policy.png"), step_pictures),
    Step("learner_pictures", ("grid", "learning", "pictures", "outdir"), ("pictures/", "learn.policy.png"),
         step_learner_pictures, when=learns),
    Step("speed", ("config", "grid", "qtable", "amaranth", "synthesis"), (), step_speed),
    Step("report", ("config", "grid", "t_start", "qtable", "image", "amaranth", "iverilog", "gate", "verilog",
                    "synthesis", "static", "pipelined", "two_agent", "ecc_costs", "faults", "thesis", "learning",
                    "eight", "dynamic", "pictures", "learner_pictures", "speed", "paths", "outdir"),
         ("report.json", "report.md", "summary.txt"), step_report, flow_metrics),
    Step("layout", ("config", "grid", "qtable", "image", "synthesis", "outdir"), ("layout/",), step_layout,
         lambda r: r.metrics, when=lambda s: s["config"].layout),
)

def _metrics(by_step):
    """``metrics.json``'s figures: every step's, in step order, a later step's figure over an earlier
    one's (the report's ``qaccel__learn__equal_to_model`` counts the dynamic environment's runs too)."""
    m = {}
    for metrics in by_step.values():
        m.update(metrics)
    return m


def run_flow(config):
    """The whole pipeline as ``config`` (a :class:`FlowConfig`) says: the :data:`STEPS` in order, those
    the config turns off skipped; returns the :class:`~qaccel.report.flow.FlowReport` (written to
    ``outdir/report.json``, ``report.md``, and every step's metrics to ``metrics.json``).

    On thesis4x4 from its own start it also reproduces the thesis's Fig 3.9 results and runs the
    on-chip learning sections (:mod:`qaccel.flow.learn`); the learner is synthesised in a second
    process while the simulations run (cancelled if a step fails). ``layout`` (about a minute on
    thesis4x4) also places, routes and checks the netlist into ``outdir/layout`` (:mod:`qaccel.layout`),
    with the power of the flow's slippery run, and adds its figures to ``metrics.json``. With a memory
    code ``ecc`` the flow also synthesises the other codes for their cost and runs a short fault campaign
    (:func:`qaccel.flow.ecc.flow_campaigns`) into ``outdir/faults``.

    Raises :class:`~qaccel.runs.inference.BackendMismatch` after writing them if any hardware
    run disagreed with the model.
    """
    t_start = time.perf_counter()
    grid = load_map(config.map_name, config.start)
    state = {"config": config, "grid": grid, "outdir": _output_dir(config), "t_start": t_start}
    by_step = run_steps(STEPS, state)
    write_metrics(state["outdir"] / "metrics.json", _metrics(by_step))
    layout = state["layout"]
    _check_results(state["report"], layout.problems if layout else [], state["outdir"], config.allow_drc)
    return state["report"]
