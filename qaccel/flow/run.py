"""The whole pipeline on one map: train, pack, simulate (model, amaranth, iverilog,
gate), Verilog, synthesis, timing, and the report.

:func:`run_flow` writes everything into ``build/NAME/`` and returns a
:class:`qaccel.report.flow.FlowReport` (also ``report.json``; ``report.md`` is its
human-readable form, and ``metrics.json`` its figures, see :mod:`qaccel.report.flow`
and :mod:`qaccel.report.metrics`). Data moves one way: the trainer is called as a
function, the map and table are packed once and that image goes to every
backend and to synthesis, and the gate-level runs use the netlist synthesised
here. Every hardware run is compared with the reference model; a difference is
recorded in the report, and after the report is written the flow raises
:class:`qaccel.runs.inference.BackendMismatch` (exit status 1) naming it.
"""

import time
from dataclasses import dataclass, replace
from pathlib import Path

from sw.gym_ref import gymnasium_success
from sw.train import TrainConfig, save_run, train

from qaccel import thesis
from qaccel.flow import learn as learn_flow
from qaccel.background import Background
from qaccel.flow.ecc import flow_campaigns, inference_costs
from qaccel.report.ecc import campaign_metrics
from qaccel.errors import UserError
from qaccel.learnconfig import FLOW_RUNS
from qaccel.layout.outputs import layout_stage
from qaccel.layout.result import LayoutCheckFailed, layout_problems
from qaccel.flow.eight import eight_learners, synthesize_eight
from qaccel.report.eight import eight_metrics
from qaccel.report.learn import learning_runs
from qaccel.maps import build_name, load_map
from qaccel.report.metrics import metrics_from_synth, write_metrics
from qaccel.pack import pack, write_image
from qaccel.pictures.flow_pictures import add_learner, flow_pictures
from qaccel.pictures.report_md import picture_runs
from qaccel.qtable import from_gymnasium, load_qtable
from qaccel.record import as_dicts
from qaccel.report.flow import (LONG_RUN_BACKEND, BackendRun, FlowReport, GreedyTiming, MapInfo, QTableInfo, RecordTable, SimulationSummary, SlipperySuccess, Speed, ThesisReproduction, VerilogInfo, write_report)
from qaccel.runconfig import RunConfig
from qaccel.runs.inference import BackendMismatch, first_difference, run_model, simulate
from qaccel.synth import VariantSummary, synthesize
from qaccel.tools import run_tool, say
from qaccel.backends.verilog import TOP, build_top, lint_argv, write_verilog

#: PRNG seed used for the flow's stochastic runs (any non-zero value would do).
FLOW_SEED = 2022


def success(records):
    return sum(r.reward for r in records) / len(records) if records else 0.0


def compare(backend, grid, q, image, run, want, **options):
    """Run ``backend`` and compare its records with the model's ``want``; return
    ``(records, BackendRun)``. A difference is recorded, not raised."""
    t0 = time.perf_counter()
    result = simulate(backend, grid, q, run, image=image, **options)
    seconds = time.perf_counter() - t0
    diff = first_difference(result.records, want)
    if diff:
        say(f"MISMATCH: the {backend} backend disagrees with the reference model: {diff}")
    return result.records, BackendRun(episodes=run.episodes, equal_to_model=diff is None, cycles=result.cycles,
                                      seconds=seconds, steps=sum(r.steps for r in result.records),
                                      success=success(result.records), difference=diff)


def train_table(grid, out, episodes, seed):
    """Train with the thesis hyperparameters (slippery, as FrozenLake); write ``out`` (.npy),
    its log and plots; return (q, QTableInfo)."""
    t0 = time.perf_counter()
    result = train(grid, TrainConfig(episodes=episodes, seed=seed, slippery=True))
    save_run(grid, result, out, plots=True)
    stem = Path(out).stem
    return result.q, QTableInfo(source="trained", file=str(out), seconds=time.perf_counter() - t0,
                                episodes=episodes, seed=seed, steps=result.steps,
                                avg_reward_per_1000=[[c, m] for c, m in result.avg_reward_per_1000],
                                curve=f"{stem}.curve.png", path_plot=f"{stem}.path.png")


def flow_runs(sim_episodes, max_steps, user_run=None, ecc="none"):
    """The runs every backend makes: 5 greedy episodes (the thesis's test), ``sim_episodes``
    slippery ones, ``sim_episodes`` with epsilon 0.1, and ``user_run`` if given; all with
    the counter widths of the widest, since one netlist serves them all, and the memory code ``ecc``.
    Returns (runs by label, the RunConfig whose widths the hardware gets)."""
    episodes = max(5, sim_episodes, user_run.episodes if user_run else 1)
    widths = RunConfig.make(episodes, max_steps, ecc=ecc)
    bits = {"episode_bits": widths.episode_bits, "step_bits": widths.step_bits, "ecc": ecc}
    runs = {
        "greedy": RunConfig.make(5, max_steps, **bits),
        "slippery": RunConfig.make(sim_episodes, max_steps, seed=FLOW_SEED, slippery=True, **bits),
        "epsilon": RunConfig.make(sim_episodes, max_steps, epsilon=6554, seed=FLOW_SEED, **bits),
    }
    if user_run is not None:
        runs["user"] = RunConfig.make(user_run.episodes, user_run.max_steps, user_run.epsilon,
                                      user_run.seed, user_run.slippery, **bits)
    return runs, widths


def write_checked_verilog(image, widths, vdir):
    """The Verilog, linted (a warning is an error); return its :class:`VerilogInfo`."""
    paths = write_verilog(image, widths, vdir)
    argv = lint_argv(paths["top"].name)
    run_tool(argv, vdir, log_path=vdir / "lint.log")  # raises on any warning
    return VerilogInfo(dir=str(vdir), files=sorted(p.name for p in paths.values()), lint="clean",
                       lint_command=" ".join(argv))


def backends_check(grid, q, image, outdir, fpga, liberty, sim_episodes, max_steps, user_run=None, ecc="none"):
    """Simulate ``image`` (``pack(grid, q)``) on every backend against the model, write the
    Verilog, synthesise. Returns (SimulationSummary, VerilogInfo, SynthReport)."""
    write_image(image, outdir / "image")
    runs, widths = flow_runs(sim_episodes, max_steps, user_run, ecc)
    model = {label: run_model(grid, q, run) for label, run in runs.items()}  # once per run, for every backend
    sim = SimulationSummary(amaranth={}, iverilog={}, gate={}, greedy_records=[])
    for label, run in runs.items():
        say(f"amaranth simulation vs model ({label}, {run.episodes} episodes) ...")
        records, sim.amaranth[label] = compare("amaranth", grid, q, image, run, model[label])
        if label == "greedy":
            sim.greedy_records = as_dicts(records)
    say("Verilog ...")
    verilog = write_checked_verilog(image, widths, outdir / "verilog")
    for label, run in runs.items():
        say(f"Icarus (generated Verilog) vs model ({label}) ...")
        _, sim.iverilog[label] = compare("iverilog", grid, q, image, run, model[label],
                                         workdir=outdir / "iverilog" / label)
    say("synthesis (Yosys, OSU018 180 nm, OpenSTA" + (f", {', '.join(fpga)}" if fpga else "") + ") ...")
    synth = synthesize(build_top(image, widths), TOP, outdir / "synth", liberty=liberty, fpga=fpga)
    say("synthesis of the static variant (no PRNG, epsilon-greedy or slip), for the cost of those blocks ...")
    static = synthesize(build_top(image, widths, dynamic=False), TOP, outdir / "synth_static", liberty=liberty)
    synth.static_variant = VariantSummary.of(static, "QAccelerator(dynamic=False): no PRNG, epsilon-greedy "
                                                     "or slip (the thesis's static greedy design)")
    synth.pipelined_variant = pipelined_check(grid, q, image, outdir, fpga, liberty, runs["slippery"],
                                              model["slippery"], widths)
    two = replace(runs["slippery"], arch="pipelined", agents=2, ecc="none")   # no memory code on two agents
    synth.two_agent_variant = pipelined_check(grid, q, image, outdir, fpga, liberty, two,
                                                run_model(grid, q, two), widths, agents=2)
    if ecc != "none":
        say("synthesis under every memory code, for their cost (docs/spec.md section 10) ...")
        synth.ecc_costs = inference_costs(image, widths, outdir, liberty, done={ecc: synth})
    for label in [k for k in ("greedy", "slippery", "user") if k in runs]:
        say(f"gate-level netlist (OSU018 cells) vs model ({label}) ...")
        _, sim.gate[label] = compare("gate", grid, q, image, runs[label], model[label], netlist=synth.netlist,
                                     workdir=outdir / "gate" / label)
    return sim, verilog, synth


def pipelined_check(grid, q, image, outdir, fpga, liberty, run, want, widths, agents=1):
    """The pipelined top (docs/spec.md section 4.2; with ``agents`` 2 the interleaved one, section
    4.3): synthesised like the thesis top (ASIC and FPGA, its memories in block RAM where the
    device has it) and run on the Icarus, Verilator and gate-level backends against the model's
    records ``want`` of ``run``. Returns its :class:`~qaccel.synth.VariantSummary` with ``backends``."""
    name = "pipelined" if agents == 1 else "two_agent"
    say(f"the {name.replace('_', '-')} top: synthesis" + (f", {', '.join(fpga)}" if fpga else "") + " ...")
    design = replace(widths, arch="pipelined", agents=agents, ecc=widths.ecc if agents == 1 else "none")
    rep = synthesize(build_top(image, design), TOP, outdir / f"synth_{name}", liberty=liberty, fpga=fpga)
    variant = VariantSummary.of(rep, "PipelinedAccelerator (--arch pipelined): block-RAM reads at the next "
                                     "position, two-stage step (docs/spec.md section 4.2)" if agents == 1 else
                                "TwoAgentAccelerator (--arch pipelined --agents 2): two agents, a step "
                                "every second cycle each (docs/spec.md section 4.3)")
    prun = replace(run, arch="pipelined", agents=agents, ecc=run.ecc if agents == 1 else "none")
    for backend in ("iverilog", "verilator", "gate"):
        say(f"the {name.replace('_', '-')} top on the {backend} backend vs model (slippery) ...")
        options = {"netlist": rep.netlist} if backend == "gate" else {}
        _, variant.backends[backend] = compare(backend, grid, q, image, prun, want,
                                               workdir=outdir / name / backend, **options)
    return variant


def _thesis_table(grid, q, image, run, rows, ecc="none"):
    run = replace(run, ecc=ecc)
    records, result = compare("amaranth", grid, q, image, run, run_model(grid, q, run))
    return RecordTable(records=as_dicts(records), cycles=result.cycles, thesis=rows,
                       equal_to_model=result.equal_to_model, difference=result.difference)


def thesis_reproduction(outdir, max_steps=100, episodes=10000, ecc="none"):
    """Thesis Fig 3.9 on thesis4x4: Tables 3.3 and 3.2 from hardware, and the
    10,000-episode slippery success of hardware (Icarus, bit-exact), model and Gymnasium."""
    grid = load_map("thesis4x4")
    q = from_gymnasium(thesis.FIG_3_9_GYM)
    image = pack(grid, q)
    say("thesis Fig 3.9 table: Table 3.3 (greedy) and Table 3.2 (slippery) on the amaranth backend ...")
    t33 = _thesis_table(grid, q, image, RunConfig.make(5, max_steps), thesis.TABLE_3_3, ecc)
    t32 = _thesis_table(grid, q, image, RunConfig.make(5, max_steps, seed=FLOW_SEED, slippery=True),
                        thesis.TABLE_3_2, ecc)
    run = RunConfig.make(episodes, max_steps, seed=FLOW_SEED, slippery=True, ecc=ecc)
    model = run_model(grid, q, run)
    say(f"thesis Fig 3.9 table: {episodes} slippery episodes on {LONG_RUN_BACKEND} (bit-exact) vs model ...")
    hw, hw_run = compare(LONG_RUN_BACKEND, grid, q, image, run, model,
                         workdir=outdir / "thesis_fig39" / LONG_RUN_BACKEND)
    say(f"thesis Fig 3.9 table: {episodes} episodes in Gymnasium FrozenLake-v1 ...")
    gym = gymnasium_success(q, episodes, seed=FLOW_SEED)
    rate = success(hw)
    return ThesisReproduction(
        table_3_3=t33, table_3_2=t32,
        slippery_success=SlipperySuccess(
            episodes=episodes, hardware=rate, model=success(model),
            hardware_equals_model=hw_run.equal_to_model, gymnasium=gym,
            std_error=(rate * (1 - rate) / episodes) ** 0.5, hardware_cycles=hw_run.cycles,
            hardware_seconds=hw_run.seconds, seed=FLOW_SEED, difference=hw_run.difference))


def speed(grid, q, max_steps, greedy, fmax):
    """Hardware time = cycles / Fmax for the 5 greedy episodes the thesis timed, beside the model's."""
    t0 = time.perf_counter()
    run_model(grid, q, RunConfig.make(5, max_steps))
    t_model = time.perf_counter() - t0
    return Speed(fmax_mhz_asic=fmax, steps_per_second=fmax * 1e6,
                 greedy_5_episodes=GreedyTiming(steps=greedy.steps, cycles=greedy.cycles,
                                                hardware_seconds=greedy.cycles / (fmax * 1e6),
                                                python_model_seconds=t_model))


def flow_metrics(rep):
    """``metrics.json`` of the flow: the synthesis metrics and the flow's own figures."""
    compared = (len(rep.simulation.runs()) + (3 if rep.thesis is not None else 0)  # + Tables 3.3, 3.2, Fig 3.9
                + learning_runs(rep.learning, rep.dynamic) + picture_runs(rep.pictures))
    m = metrics_from_synth(rep.synthesis)
    m.update({
        "qaccel__backends__equal_to_model": rep.equal_to_model,
        "qaccel__backend_runs__count": compared,
        "qaccel__backend_runs__mismatch__count": len(rep.differences()),
        "qaccel__greedy__success": rep.simulation.amaranth["greedy"].success,
        "qaccel__slippery__success": rep.simulation.amaranth["slippery"].success,
        "qaccel__flow__seconds": rep.seconds,
    })
    st = rep.synthesis.static_variant
    if st is not None:
        m["qaccel__static__instance__area"] = st.total_um2
        m["qaccel__static__fmax__mhz"] = st.fmax_mhz
    for name, pv in (("pipelined", rep.synthesis.pipelined_variant),
                     ("two_agent", rep.synthesis.two_agent_variant)):
        if pv is None:
            continue
        m[f"qaccel__{name}__instance__area"] = pv.total_um2
        m[f"qaccel__{name}__fmax__mhz"] = pv.fmax_mhz
        m[f"qaccel__{name}__equal_to_model"] = all(r.equal_to_model for r in pv.backends.values())
        for p in pv.fpga:
            d = p["device"].replace("-", "_")
            m[f"qaccel__{name}__{d}__fmax__mhz"] = p["fmax_mhz"]
            m[f"qaccel__{name}__{d}__bram__count"] = p["brams"]
    if rep.qtable.source == "trained":
        m["qaccel__train__seconds"] = rep.qtable.seconds
    if rep.thesis is not None:
        ss = rep.thesis.slippery_success
        m["qaccel__thesis__slippery_success"] = ss.hardware
        m["qaccel__thesis__gymnasium_success"] = ss.gymnasium
        m["qaccel__thesis__equal_to_model"] = ss.hardware_equals_model
    m.update(learning_metrics(rep.learning, rep.dynamic))
    m.update(campaign_metrics(rep.faults or []))
    return m


def learning_metrics(ocl, dyn):
    """The figures of the on-chip learning sections (none when they were not run)."""
    m = {}
    if ocl is not None:
        t, a = ocl.throughput, ocl.synthesis.asic
        runs = [ocl.run] + ([ocl.gate] if ocl.gate else []) + ([dyn.continued, dyn.scratch] if dyn else [])
        m.update({
            "qaccel__learn__fmax__mhz": t.fmax_mhz,
            "qaccel__learn__updates_per_cycle": t.updates_per_cycle,
            "qaccel__learn__updates_per_second": t.updates_per_second,
            "qaccel__learn__instance__area": a.total_um2,
            "qaccel__learn__flip_flop__count": a.total_flip_flops,
            "qaccel__learn__bubble__count": t.bubbles,
            "qaccel__learn__equal_to_model": all(r.equal_to_model for r in runs),
            "qaccel__learn__iverilog__seconds": ocl.run.seconds,
            "qaccel__learn__policy_success": ocl.learned_policy.hardware,
            "qaccel__learn__best_success": ocl.best_success,
        })
        if ocl.learned_policy.gymnasium is not None:
            m["qaccel__learn__policy_gymnasium_success"] = ocl.learned_policy.gymnasium
        if ocl.trainer_policy is not None:
            m["qaccel__learn__trainer_policy_success"] = ocl.trainer_policy.hardware
        if ocl.eight is not None:
            m.update(eight_metrics(ocl.eight))
    if dyn is not None:
        m.update({"qaccel__dynamic__target": dyn.target, "qaccel__dynamic__best_success": dyn.best_success,
                  "qaccel__dynamic__continued__episodes": dyn.continued_episodes,
                  "qaccel__dynamic__scratch__episodes": dyn.scratch_episodes})
    return m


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


def _qtable(config, grid, outdir):
    """The Q-table: the given one, or trained into ``outdir/q.npy``; returns (q, QTableInfo)."""
    if config.qtable:
        q = load_qtable(config.qtable, grid.n_states, config.qtable_order)
        return q, QTableInfo(source=str(config.qtable), order=config.qtable_order)
    say(f"training {config.train_episodes} slippery episodes (thesis Table 3.4 hyperparameters) ...")
    return train_table(grid, outdir / "q.npy", config.train_episodes, config.train_seed)


def _learner_syntheses(config, grid, outdir):
    """The syntheses of the learner and the eight-learner top, started in the background;
    (None, None) when the learning sections are not run."""
    say("synthesis of the learner and of the eight-learner top (Yosys, OSU018, OpenSTA), in the background ...")
    cfg = learn_flow.learn_config(grid, config.learn_episodes)
    learner = Background(learn_flow.synthesize_learner, grid, cfg, outdir / "synth_learn", liberty=config.liberty)
    cfg = learn_flow.learn_config(grid, config.learn_episodes)
    eight_synth = Background(synthesize_eight, grid, cfg, outdir / "synth_eight", liberty=config.liberty)
    return learner, eight_synth


def _learning_sections(config, grid, outdir, q, qinfo, learner, eight_synth):
    """The on-chip learning, eight-learner and dynamic-environment sections; returns
    (learning, dynamic, the first learning run, its LearnConfig)."""
    label = "float trainer (q.npy)" if qinfo.source == "trained" else f"given table ({qinfo.source})"
    learning, first, cfg = learn_flow.on_chip_learning(grid, outdir, q, learner, episodes=config.learn_episodes,
                                                       gate_episodes=config.gate_learn_episodes,
                                                       eval_episodes=config.learn_eval_episodes,
                                                       eval_seed=FLOW_SEED, trainer_label=label)
    learning.eight = eight_learners(grid, cfg, outdir, eight_synth, LONG_RUN_BACKEND, config.learn_eval_episodes,
                                    FLOW_SEED, learn_flow.policy_success, say, runs=config.learn_runs)
    dynamic = None
    if config.dynamic_episodes:
        dynamic = learn_flow.dynamic_environment(first.q, cfg, outdir, config.dynamic_episodes)
    return learning, dynamic, first, cfg


def _pictures(config, grid, q, image, qinfo, outdir, thesis_case):
    """The pictures section: policy maps, and episodes, visits and waveforms of the hardware."""
    say("pictures: policy maps; episodes, visits and waveforms from the hardware's trace and VCD ...")
    table = "float trainer's table (q.npy)" if qinfo.source == "trained" else f"given table ({qinfo.source})"
    run = RunConfig.make(config.sim_episodes, config.max_steps, seed=FLOW_SEED, slippery=True)
    return flow_pictures(grid, q, image, run, outdir, table,
                         from_gymnasium(thesis.FIG_3_9_GYM) if thesis_case else None,
                         trained=qinfo.source == "trained")


def _sections(config, grid, q, image, qinfo, outdir, thesis_case, learner, eight_synth):
    """Every section after the table: backends, Verilog and synthesis, faults, the thesis
    reproduction, on-chip learning and pictures; returns them as FlowReport keywords."""
    sim, verilog, synth = backends_check(grid, q, image, outdir, list(config.fpga or ()), config.liberty,
                                         config.sim_episodes, config.max_steps, config.user_run, config.ecc)
    th = learning = dynamic = faults = None
    if config.ecc != "none":
        say("fault campaign on the memories (Verilator; docs/spec.md section 10.4) ...")
        faults = flow_campaigns(grid, q, image, workdir=outdir / "faults")
    if thesis_case:
        th = thesis_reproduction(outdir, ecc=config.ecc)  # FrozenLake 4x4: 100 steps, whatever --max-steps
    if learner is not None:
        learning, dynamic, first, cfg = _learning_sections(config, grid, outdir, q, qinfo, learner, eight_synth)
    pictures = _pictures(config, grid, q, image, qinfo, outdir, thesis_case)
    if learning is not None:
        add_learner(pictures, grid, first.q, cfg, outdir)
    return dict(simulation=sim, verilog=verilog, synthesis=synth, thesis=th, learning=learning, dynamic=dynamic,
                pictures=pictures, faults=faults)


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


def run_flow(config):
    """The whole pipeline as ``config`` (a :class:`FlowConfig`) says; returns the
    :class:`~qaccel.report.flow.FlowReport` (written to ``outdir/report.json``, ``report.md`` and
    ``metrics.json``).

    On thesis4x4 from its own start it also reproduces the thesis's Fig 3.9 results and runs the
    on-chip learning sections (:mod:`qaccel.flow.learn`); the learner is synthesised in a second
    process while the simulations run. ``layout`` (about a minute on thesis4x4) also places, routes
    and checks the netlist into ``outdir/layout`` (:mod:`qaccel.layout`), with the power of the
    flow's slippery run, and adds its figures to ``metrics.json``. With a memory code ``ecc`` the
    flow also synthesises the other codes for their cost and runs a short fault campaign
    (:func:`qaccel.flow.ecc.flow_campaigns`) into ``outdir/faults``.

    Raises :class:`~qaccel.runs.inference.BackendMismatch` after writing them if any hardware
    run disagreed with the model.
    """
    t_start = time.perf_counter()
    grid = load_map(config.map_name, config.start)
    outdir = _output_dir(config)
    q, qinfo = _qtable(config, grid, outdir)
    image = pack(grid, q)
    thesis_case = grid.name == "thesis4x4" and tuple(grid.start) == (0, 0)
    learner = eight_synth = None
    if thesis_case and config.learn_episodes:
        learner, eight_synth = _learner_syntheses(config, grid, outdir)
    try:
        sections = _sections(config, grid, q, image, qinfo, outdir, thesis_case, learner, eight_synth)
    except BaseException:
        if learner is not None:
            learner.cancel()
            eight_synth.cancel()
        raise
    sim, synth = sections["simulation"], sections["synthesis"]
    report = FlowReport(
        map=MapInfo(grid.name, grid.rows, grid.cols, list(grid.start), grid.letters()), qtable=qinfo,
        image=image.meta, speed=speed(grid, q, config.max_steps, sim.amaranth["greedy"], synth.timing.fmax_mhz),
        seconds=time.perf_counter() - t_start, ecc=config.ecc, **sections)
    write_report(report, outdir)
    m = flow_metrics(report)
    problems = []
    if config.layout:
        lm, problems = layout_figures(grid, q, image, synth, outdir, config.sim_episodes, config.max_steps,
                                      config.user_run, config.ecc)
        m.update(lm)
    write_metrics(outdir / "metrics.json", m)
    _check_results(report, problems, outdir, config.allow_drc)
    return report
