"""The flow as typed steps, in the spirit of OpenLane 2's ``Step``: each :class:`Step` names what it
reads (the flow's inputs and earlier steps' results), the files and folders it writes under the output
directory, how it runs and which metrics (:data:`qaccel.report.metrics.METRICS` names) its result gives;
:func:`run_steps` runs a list of them in order. Below them, the flow's steps themselves (``step_NAME``,
each ``(inputs) -> result``), their result types and the runs they share; :data:`qaccel.flow.run.STEPS`
lists them in order (docs/architecture.md, "The flow's steps")."""

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from sw.gym_ref import gymnasium_success
from sw.train import TrainConfig, save_run, train

from qaccel import thesis
from qaccel.flow import learn as learn_flow
from qaccel.flow.ecc import flow_campaigns, inference_costs
from qaccel.flow.eight import eight_learners
from qaccel.maps import load_map
from qaccel.report.arch import Architectures
from qaccel.report.ecc import EccCosts
from qaccel.pack import pack, write_image
from qaccel.pictures.flow_pictures import add_learner, flow_pictures
from qaccel.qtable import from_gymnasium, load_qtable
from qaccel.record import as_dicts, success_rate
from qaccel.report.flow import (LONG_RUN_BACKEND, BackendRun, FlowReport, GreedyTiming, MapInfo, QTableInfo,
                                RecordTable, SimulationSummary, SlipperySuccess, Speed, ThesisReproduction,
                                VerilogInfo, write_report)
from qaccel.runconfig import RunConfig
from qaccel.runs.inference import first_difference, run_model, simulate
from qaccel.synth import VariantSummary, synthesize
from qaccel.tools import run_tool, say
from qaccel.backends.verilog import TOP, build_top, lint_argv, write_verilog


def no_metrics(result):
    """The metrics of a step that has none."""
    return {}


@dataclass(frozen=True)
class Step:
    """One step of a flow.

    name
        the step's name; its result is the state's entry of that name (None when the step was skipped).
    reads
        the state entries ``run`` may read: the flow's inputs (``config``, ``grid``, ``outdir``, ...) and
        earlier steps' names.
    writes
        the files (``q.npy``) and folders (``synth/``) it writes under the output directory.
    run
        ``run(inputs) -> result``, ``inputs`` an :class:`Inputs` of its ``reads``.
    metrics
        ``metrics(result) -> dict`` of metric names and values (default: none).
    when
        ``when(state) -> bool``: False skips the step (None: always run).
    cancel
        ``cancel(result)``, called when a later step raises (a job the step started in the background).
    """

    name: str
    reads: tuple
    writes: tuple
    run: Callable
    metrics: Callable = no_metrics
    when: Callable | None = None
    cancel: Callable | None = None


class Inputs:
    """What a step reads: the state's entries named in its ``reads``, as attributes; reading any other
    raises :class:`AttributeError` naming the step."""

    def __init__(self, state, step):
        self._values = {name: state[name] for name in step.reads}
        self._step = step.name

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"step {self._step!r} reads {name!r} but does not declare it") from None


def run_steps(steps, state):
    """Run ``steps`` in order on ``state`` (a dict: the flow's inputs), adding each step's result under
    its name (None when skipped); return ``{step name: its metrics}`` (empty for a skipped step). When a
    step raises, the ``cancel`` of every step run before it is called on its result, then the error goes on."""
    done, metrics = [], {}
    try:
        for step in steps:
            if step.when is not None and not step.when(state):
                state[step.name], metrics[step.name] = None, {}
                continue
            state[step.name] = step.run(Inputs(state, step))
            done.append(step)
            metrics[step.name] = step.metrics(state[step.name])
    except BaseException:
        for step in done:
            if step.cancel is not None:
                step.cancel(state[step.name])
        raise
    return metrics


# ---------------------------------------------------------------- the runs the steps share

#: PRNG seed used for the flow's stochastic runs (any non-zero value would do).
FLOW_SEED = 2022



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
                                      success=success_rate(result.records), difference=diff)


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
    rate = success_rate(hw)
    return ThesisReproduction(
        table_3_3=t33, table_3_2=t32,
        slippery_success=SlipperySuccess(
            episodes=episodes, hardware=rate, model=success_rate(model),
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


def load_or_train(config, grid, outdir):
    """The Q-table: the given one, or trained into ``outdir/q.npy``; returns (q, QTableInfo)."""
    if config.qtable:
        q = load_qtable(config.qtable, grid.n_states, config.qtable_order)
        return q, QTableInfo(source=str(config.qtable), order=config.qtable_order)
    say(f"training {config.train_episodes} slippery episodes (thesis Table 3.4 hyperparameters) ...")
    return train_table(grid, outdir / "q.npy", config.train_episodes, config.train_seed)


# ---------------------------------------------------------------- the steps' results

@dataclass
class FlowTable:
    """The ``qtable`` step's result: the Q-table ``q`` and where it came from (``info``)."""

    q: object
    info: QTableInfo


@dataclass
class FlowRuns:
    """The ``model`` step's result: the runs of every backend by label, the RunConfig whose widths the
    hardware gets, and the model's records of each run (:func:`flow_runs`)."""

    runs: dict
    widths: RunConfig
    model: dict


@dataclass
class AmaranthRuns:
    """The ``amaranth`` step's result: run label -> BackendRun, and the greedy run's records (as dicts)."""

    runs: dict
    greedy_records: list


@dataclass
class FlowLearning:
    """The ``learning`` step's result: the section, the hardware run's LearnResult, its LearnConfig."""

    section: object   # OnChipLearning
    first: object
    cfg: object


def _thesis_grid(grid):
    """thesis4x4 from its own start: the thesis reproduction and the learning sections."""
    return grid.name == "thesis4x4" and tuple(grid.start) == (0, 0)


def thesis_case(state):
    return _thesis_grid(state["grid"])


def _table_label(info, what):
    return f"float trainer{what} (q.npy)" if info.source == "trained" else f"given table ({info.source})"


def coded(state):
    return state["config"].ecc != "none"


def learns(state):
    return state["learning"] is not None


# ---------------------------------------------------------------- the steps

def step_qtable(i):
    return FlowTable(*load_or_train(i.config, i.grid, i.outdir))


def step_image(i):
    image = pack(i.grid, i.qtable.q)
    write_image(image, i.outdir / "image")
    return image


def step_model(i):
    c = i.config
    runs, widths = flow_runs(c.sim_episodes, c.max_steps, c.user_run, c.ecc)
    return FlowRuns(runs, widths, {label: run_model(i.grid, i.qtable.q, run) for label, run in runs.items()})


def step_amaranth(i):
    out, greedy = {}, []
    for label, run in i.model.runs.items():
        say(f"amaranth simulation vs model ({label}, {run.episodes} episodes) ...")
        records, out[label] = compare("amaranth", i.grid, i.qtable.q, i.image, run, i.model.model[label])
        if label == "greedy":
            greedy = as_dicts(records)
    return AmaranthRuns(out, greedy)


def step_verilog(i):
    say("Verilog ...")
    return write_checked_verilog(i.image, i.model.widths, i.outdir / "verilog")


def step_iverilog(i):
    out = {}
    for label, run in i.model.runs.items():
        say(f"Icarus (generated Verilog) vs model ({label}) ...")
        _, out[label] = compare("iverilog", i.grid, i.qtable.q, i.image, run, i.model.model[label],
                                workdir=i.outdir / "iverilog" / label)
    return out


def step_synthesis(i):
    fpga = list(i.config.fpga or ())
    say("synthesis (Yosys, OSU018 180 nm, OpenSTA" + (f", {', '.join(fpga)}" if fpga else "") + ") ...")
    return synthesize(build_top(i.image, i.model.widths), TOP, i.outdir / "synth", liberty=i.config.liberty,
                      fpga=fpga)


def step_static(i):
    say("synthesis of the static variant (no PRNG, epsilon-greedy or slip), for the cost of those blocks ...")
    static = synthesize(build_top(i.image, i.model.widths, dynamic=False), TOP, i.outdir / "synth_static",
                        liberty=i.config.liberty)
    return VariantSummary.of(static, "QAccelerator(dynamic=False): no PRNG, epsilon-greedy or slip (the thesis's "
                                     "static greedy design)")


def step_pipelined(i):
    return pipelined_check(i.grid, i.qtable.q, i.image, i.outdir, list(i.config.fpga or ()), i.config.liberty,
                           i.model.runs["slippery"], i.model.model["slippery"], i.model.widths)


def step_two_agent(i):
    two = replace(i.model.runs["slippery"], arch="pipelined", agents=2, ecc="none")   # no memory code on two agents
    return pipelined_check(i.grid, i.qtable.q, i.image, i.outdir, list(i.config.fpga or ()), i.config.liberty, two,
                           run_model(i.grid, i.qtable.q, two), i.model.widths, agents=2)


def step_ecc_costs(i):
    say("synthesis under every memory code, for their cost (docs/spec.md section 10) ...")
    return EccCosts(inference_costs(i.image, i.model.widths, i.outdir, i.config.liberty,
                                    done={i.config.ecc: i.synthesis}))


def step_gate(i):
    out, runs = {}, i.model.runs
    for label in [k for k in ("greedy", "slippery", "user") if k in runs]:
        say(f"gate-level netlist (OSU018 cells) vs model ({label}) ...")
        _, out[label] = compare("gate", i.grid, i.qtable.q, i.image, runs[label], i.model.model[label],
                                netlist=i.synthesis.netlist, workdir=i.outdir / "gate" / label)
    return out


def step_faults(i):
    say("fault campaign on the memories (Verilator; docs/spec.md section 10.4) ...")
    return flow_campaigns(i.grid, i.qtable.q, i.image, workdir=i.outdir / "faults")


def step_thesis(i):
    return thesis_reproduction(i.outdir, ecc=i.config.ecc)  # FrozenLake 4x4: 100 steps, whatever --max-steps


def step_learning(i):
    c = i.config
    section, first, cfg = learn_flow.on_chip_learning(
        i.grid, i.outdir, i.qtable.q, i.learner_syntheses.learner, episodes=c.learn_episodes,
        gate_episodes=c.gate_learn_episodes, eval_episodes=c.learn_eval_episodes, eval_seed=FLOW_SEED,
        trainer_label=_table_label(i.qtable.info, ""))
    return FlowLearning(section, first, cfg)


def step_eight(i):
    return eight_learners(i.grid, i.learning.cfg, i.outdir, i.learner_syntheses.eight, LONG_RUN_BACKEND,
                          i.config.learn_eval_episodes, FLOW_SEED, learn_flow.policy_success, say,
                          runs=i.config.learn_runs)


def step_dynamic(i):
    return learn_flow.dynamic_environment(i.learning.first.q, i.learning.cfg, i.outdir, i.config.dynamic_episodes)


def step_pictures(i):
    """The pictures section: policy maps, and episodes, visits and waveforms of the hardware."""
    say("pictures: policy maps; episodes, visits and waveforms from the hardware's trace and VCD ...")
    info, c = i.qtable.info, i.config
    run = RunConfig.make(c.sim_episodes, c.max_steps, seed=FLOW_SEED, slippery=True)
    return flow_pictures(i.grid, i.qtable.q, i.image, run, i.outdir, _table_label(info, "'s table"),
                         from_gymnasium(thesis.FIG_3_9_GYM) if _thesis_grid(i.grid) else None,
                         trained=info.source == "trained")


def step_learner_pictures(i):
    return add_learner(i.pictures, i.grid, i.learning.first.q, i.learning.cfg, i.outdir)


def step_speed(i):
    return speed(i.grid, i.qtable.q, i.config.max_steps, i.amaranth.runs["greedy"], i.synthesis.timing.fmax_mhz)


def step_report(i):
    """The :class:`FlowReport` of every section, written (``report.json``, ``report.md``, ``summary.txt``)."""
    g = i.grid
    learning = None if i.learning is None else replace(i.learning.section, eight=i.eight)
    report = FlowReport(
        map=MapInfo(g.name, g.rows, g.cols, list(g.start), g.letters()), qtable=i.qtable.info, image=i.image.meta,
        simulation=SimulationSummary(amaranth=i.amaranth.runs, iverilog=i.iverilog, gate=i.gate,
                                     greedy_records=i.amaranth.greedy_records),
        verilog=i.verilog, synthesis=i.synthesis, thesis=i.thesis, speed=i.speed,
        seconds=time.perf_counter() - i.t_start, learning=learning, dynamic=i.dynamic,
        pictures=i.learner_pictures or i.pictures, ecc=i.config.ecc, faults=i.faults,
        architectures=Architectures(static=i.static, pipelined=i.pipelined, two_agent=i.two_agent),
        ecc_costs=i.ecc_costs, paths=i.paths)
    write_report(report, i.outdir)
    return report
