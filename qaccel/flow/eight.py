"""The eight-learner top in the flow (docs/spec.md section 9.7): its synthesis, and its hardware
learning run against the model with the learned tables' greedy success and its throughput.

:func:`synthesize_eight` is also ``qaccel synth --learn --agents 8``; :func:`eight_learners` fills a
:class:`qaccel.report.eight.EightLearners` for the flow's "On-chip learning" section
(``report.json`` ``learning.eight``).
"""

import time
from pathlib import Path

import numpy as np

from qaccel.background import Background
from qaccel.runs.eight import AGENTS, ModelRuns, first_agents_difference, learn_eight_on, updates_per_cycle
from qaccel.report.eight import EightLearners
from qaccel.learnconfig import FLOW_RUNS
from qaccel.backends.verilator.eight import TOP as EIGHT_TOP
from qaccel.backends.amaranth.eight import build as build_eight
from qaccel.report.metrics import metrics_from_learner_synth, write_metrics
from qaccel.prng import agent_seed
from qaccel.report.flow import learner_synth_markdown, write_json
from qaccel.report import sram as sram_report
from qaccel.runconfig import RunConfig
from qaccel.record import success_rate
from qaccel.runs.inference import run_model
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize


def greedy_successes(grid, tables, run):
    """The greedy success of each float table over ``run`` (a RunConfig) on the model."""
    return [success_rate(run_model(grid, t, run)) for t in tables]


def synthesize_eight(grid, cfg, outdir, liberty=None, fpga=None, clock_ns=None, title=None):
    """Synthesise the eight-learner top sized for ``grid`` and ``cfg`` (module ``eight_top``) into
    ``outdir``; write ``report.json``, ``report.md``, ``metrics.json`` and ``sram_macros.json`` (its
    memories as SRAM macros, apart from the cell area: :func:`qaccel.report.sram.eight_section`)
    there; return the :class:`~qaccel.synth.SynthReport`."""
    outdir = Path(outdir)
    design = build_eight(grid, cfg)
    rep = synthesize(design, EIGHT_TOP, outdir, liberty=liberty, fpga=fpga, clock_ns=clock_ns,
                     generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
    write_json(outdir / "report.json", rep)
    title = title or (f"qaccel synth --learn --agents {AGENTS}: {grid.name} ({grid.rows}x{grid.cols}, "
                      f"{cfg.n_actions} actions, W = {cfg.q_bits}), {EIGHT_TOP}")
    macros = sram_report.eight_section(rep, grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, design.tile_bits)
    write_json(outdir / "sram_macros.json", macros)
    sections = sram_report.markdown(macros, sram_report.EIGHT_WORDING)
    (outdir / "report.md").write_text(learner_synth_markdown(rep, title, agents=AGENTS, sections=sections) + "\n")
    write_metrics(outdir / "metrics.json", {**metrics_from_learner_synth(rep), "qaccel__learn__agents": AGENTS,
                                            **sram_report.metrics(macros, "qaccel__eight__")})
    return rep


def eight_learners(grid, cfg, outdir, synthesis, backend, eval_episodes, eval_seed, policy_success, say,
                   runs=FLOW_RUNS):
    """Run a job of ``runs`` runs (``cfg`` each) on the eight-learner top on ``backend`` (the flow's
    long-run backend), compare with the model, evaluate every learned table greedily and the best
    one on the inference hardware (``policy_success``, :func:`qaccel.flow.learn.policy_success`);
    ``synthesis`` its SynthReport or an object whose ``result()`` gives it. The model runs and the
    greedy evaluations are shared among the cores. Returns an :class:`EightLearners`."""
    outdir = Path(outdir)
    say(f"eight learners: {runs} runs of {cfg.episodes} slippery episodes on the {backend} eight-learner top "
        f"vs the model ...")
    model = ModelRuns(grid, cfg, runs=runs)
    try:
        t0 = time.perf_counter()
        work = outdir / "eight" / backend
        work.mkdir(parents=True, exist_ok=True)
        got, cycles = learn_eight_on(backend, grid, cfg, runs=runs,
                                      **({"workdir": work} if backend == "verilator" else {}))
        seconds = time.perf_counter() - t0
        want = model.result()
    except BaseException:
        model.cancel()
        raise
    diff = first_agents_difference(got, want)
    if diff:
        say(f"MISMATCH: the {backend} eight-learner top disagrees with the fixed-point model: {diff}")
    tables = np.stack([np.asarray(r.q, dtype=np.float64) / 2.0 ** cfg.q_frac for r in got])
    np.save(outdir / "eight.npy", tables)
    run = RunConfig.make(eval_episodes, cfg.max_steps, seed=eval_seed, slippery=True)
    half = len(tables) // 2
    other = Background(greedy_successes, grid, tables[half:], run)
    try:
        greedy = greedy_successes(grid, tables[:half], run) + other.result()
    except BaseException:
        other.cancel()
        raise
    best = int(np.argmax(greedy))
    say(f"eight learners: the best table (run {best}) on the inference hardware ...")
    (outdir / "eight" / "policy").mkdir(parents=True, exist_ok=True)
    best_policy = policy_success(grid, tables[best], f"eight-learner top, run {best} (q / 2^F)",
                                 outdir / "eight" / "policy", eval_episodes, eval_seed, cfg.max_steps,
                                 grid.name == "thesis4x4")
    if hasattr(synthesis, "result"):
        say("eight learners: waiting for the synthesis ...")
        synthesis = synthesis.result()
    steps = [r.steps for r in got]
    upc = updates_per_cycle(got, cycles)
    fmax = synthesis.timing.fmax_mhz
    a = synthesis.asic
    return EightLearners(
        episodes=cfg.episodes, runs=runs, seeds=[agent_seed(cfg.seed, k) for k in range(runs)], backend=backend,
        equal_to_model=diff is None, difference=diff, steps=steps, cycles=cycles,
        idle_cycles=cycles - sum(steps), updates_per_cycle=upc, seconds=seconds,
        success_during=[success_rate(res.records) for res in got],
        eval_episodes=eval_episodes, eval_seed=eval_seed, greedy_success=greedy, best=best,
        best_policy=best_policy, qtables="eight.npy", fmax_mhz=fmax,
        updates_per_second=None if fmax is None else upc * fmax * 1e6, area_um2=a.total_um2,
        flip_flops=a.total_flip_flops, critical_path=synthesis.timing.critical_path,
        logic_levels=synthesis.timing.logic_levels,
        fpga=[{"device": f.device, "luts": f.luts_design, "ffs": f.ffs_design, "brams": f.brams,
               "fmax_mhz": f.fmax_mhz} for f in synthesis.fpga])
