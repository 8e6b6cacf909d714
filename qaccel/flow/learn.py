"""On-chip learning in the flow: the learner learns the thesis map on hardware, runs what it
learned, is synthesised, and learns a changed map on from its own table (docs/spec.md section 9).

:func:`on_chip_learning` is the "On-chip learning" section of ``qaccel flow``
on thesis4x4: one hardware learning run (10,000 slippery episodes, thesis
Table 3.4 hyperparameters, W = 16, :meth:`~qaccel.learnconfig.LearnConfig.make`
defaults, seed 1 as ``qaccel learn``) on the ``verilator`` learning backend (the flow's
long-run backend; Icarus runs the short learner checks of the tests),
compared with the fixed-point model; its learning curve from the hardware's
own records; the learned table (q / 2^F) and the float trainer's table run on
the inference hardware and in Gymnasium; updates per cycle and per second at
the learner's OpenSTA Fmax; and a short gate-level learning run on the
learner's netlist. That same run's final table starts
:func:`dynamic_environment`, the thesis's dynamic environment (section
5.2.2). :func:`synthesize_learner` is also ``qaccel synth --learn``.

Every comparison is recorded, not raised: :mod:`qaccel.flow.run` raises after the
report is written. The learning backends are called through
:func:`qaccel.runs.learning.learn_on`, so a test can replace one.
"""

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from sw.env import GridWorld
from sw.gym_ref import gymnasium_success
from sw.plots import success_curve, success_per_block

from qaccel.report.ecc import EccCost, learner_words
from qaccel.report.learn import DynamicEnvironment, LearnRun, LearnThroughput, OnChipLearning, PolicySuccess
from qaccel.backends.iverilog.learner import TOP as LEARNER_TOP
from qaccel.backends.iverilog.learner import build_learner
from qaccel.backends.amaranth.pipelined_learner import build_pipelined, pipelined_walls
from qaccel.learnconfig import LearnConfig
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.maps import parse_map, reachable
from qaccel.memmap import MemMap
from qaccel.report.metrics import metrics_from_learner_synth, write_metrics
from qaccel.pack import pack
from qaccel.report.flow import LONG_RUN_BACKEND, learner_synth_markdown, write_json
from qaccel.report import sram as sram_report
from qaccel.runconfig import RunConfig, bits_for
from qaccel.record import success_rate
from qaccel.runs.inference import first_difference, run_model, simulate
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS, Tile
from qaccel.tools import say

#: The hardware learning run of the flow: episodes, and the seed of ``qaccel learn``.
LEARN_EPISODES, LEARN_SEED = 10000, 1
#: Episodes of the gate-level learning check on the learner's netlist.
GATE_EPISODES = 30
#: Slippery episodes the learned table is run for on the inference hardware.
EVAL_EPISODES = 10000

#: The dynamic environment's second map: thesis4x4 with the goal moved from (3,3) to (2,2) and the
#: old goal cell a hole (the goal stays reachable; checked by :func:`dynamic_map`).
DYNAMIC_MAP = ("SFFF", "FHFH", "FFGH", "HFFH")
DYNAMIC_NAME = "thesis4x4-moved-goal"
DYNAMIC_EPISODES = 5000
#: The success to reach, over a sliding window of WINDOW episodes (or the map's best, if lower).
TARGET_SUCCESS, WINDOW = 0.7, 1000


#: The module name of the pipelined learner's netlists (docs/spec.md 9.9).
PIPELINED_TOP = "plearner_top"


def learn_config(grid, episodes, seed=LEARN_SEED, episode_bits=None):
    """The flow's learning run on ``grid``: thesis Table 3.4, W = 16, slippery, the default step limit."""
    return LearnConfig.make(episodes, None, slippery=True, seed=seed, grid=grid, episode_bits=episode_bits)


# ---------------------------------------------------------------- synthesis

def synthesize_learner(grid, cfg, outdir, liberty=None, fpga=None, clock_ns=None, title=None, learner="classic",
                       constant_hyper=False):
    """Synthesise the learner sized for ``grid`` and ``cfg`` (``build_learner``, module
    ``qlearner_top``, with ``constant_hyper`` cfg's alpha_q and gamma_q folded in; with ``learner``
    "pipelined" :func:`build_pipelined`, module :data:`PIPELINED_TOP`) into ``outdir``; write ``report.json``, ``report.md`` and ``metrics.json``
    there (the pipelined learner also ``sram_macros.json``, its memories as SRAM macros:
    :mod:`qaccel.report.sram`); return the :class:`~qaccel.synth.SynthReport`."""
    outdir = Path(outdir)
    top = PIPELINED_TOP if learner == "pipelined" else LEARNER_TOP
    design = (build_pipelined(grid, cfg, trace=False) if learner == "pipelined" else
              build_learner(grid, cfg, constant_hyper=constant_hyper))
    rep = synthesize(design, top, outdir, liberty=liberty, fpga=fpga, clock_ns=clock_ns,
                     generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
    if cfg.ecc != "none":            # docs/spec.md section 10: next to the learner without a code
        base = synthesize(build_learner(grid, replace(cfg, ecc="none")), LEARNER_TOP, outdir / "synth_ecc_none",
                          liberty=liberty, clock_ns=clock_ns, generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
        rep.ecc_costs = [EccCost.of(mode, r, learner_words(cfg)) for mode, r in (("none", base), (cfg.ecc, rep))]
    write_json(outdir / "report.json", rep)
    title = title or (f"qaccel synth --learn: {grid.name} ({grid.rows}x{grid.cols}, {cfg.n_actions} actions, "
                      f"W = {cfg.q_bits}), learner {top}"
                      + (f", alpha_q {cfg.alpha_q} and gamma_q {cfg.gamma_q} folded" if constant_hyper else ""))
    sections, macro_metrics = (), {}
    if learner == "pipelined":       # its memories as SRAM macros, apart from the cell area (docs/sram.md)
        tile_bits = WALL_TILE_BITS if pipelined_walls(grid, cfg) else TILE_BITS    # the walls form: 3 (11.1)
        macros = sram_report.macro_section(rep, grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, tile_bits)
        write_json(outdir / "sram_macros.json", macros)
        sections, macro_metrics = sram_report.markdown(macros), sram_report.metrics(macros)
    (outdir / "report.md").write_text(learner_synth_markdown(rep, title, sections=sections, learner=learner) + "\n")
    write_metrics(outdir / "metrics.json", {**metrics_from_learner_synth(rep), **macro_metrics})
    return rep


# ---------------------------------------------------------------- runs against the model

def compare_learning(backend, grid, cfg, q_init=None, start_table="zero", **options):
    """Learn on ``backend`` and compare with the model; ``(LearnResult, LearnRun)``. A difference
    is recorded in the LearnRun, not raised."""
    t0 = time.perf_counter()
    got, cycles = learn_on(backend, grid, cfg, q_init, **options)
    seconds = time.perf_counter() - t0
    want, _ = learn_on("model", grid, cfg, q_init)
    diff = first_learn_difference(got, want)
    if diff:
        say(f"MISMATCH: the {backend} learner disagrees with the fixed-point model: {diff}")
    steps = sum(r.steps for r in got.records)
    depth = MemMap(grid.rows, grid.cols).depth
    return got, LearnRun(backend=backend, map=grid.name, episodes=cfg.episodes, start_table=start_table,
                         equal_to_model=diff is None, cycles=cycles, steps=steps,
                         bubbles=None if cycles is None else cycles - steps - depth - 1,
                         success=success_rate(got.records), saturated=bool(got.saturated), seconds=seconds,
                         difference=diff)



def policy_success(grid, q, table, outdir, episodes, seed, max_steps, gym=True):
    """The greedy policy of the float table ``q`` for ``episodes`` slippery episodes on the inference
    hardware (Icarus) against the model, and in Gymnasium's FrozenLake-v1 (4x4 maps only)."""
    run = RunConfig.make(episodes, max_steps, seed=seed, slippery=True)
    t0 = time.perf_counter()
    hw = simulate(LONG_RUN_BACKEND, grid, q, run, image=pack(grid, q), workdir=outdir).records
    seconds = time.perf_counter() - t0
    want = run_model(grid, q, run)
    diff = first_difference(hw, want)
    if diff:
        say(f"MISMATCH: the {LONG_RUN_BACKEND} backend disagrees with the reference model ({table}): {diff}")
    rate = success_rate(hw)
    gym_rate = None
    if gym:
        gym_rate = gymnasium_success(q, episodes, seed=seed)
    return PolicySuccess(table=table, episodes=episodes, seed=seed, hardware=rate, model=success_rate(want),
                         backend=LONG_RUN_BACKEND,
                         equal_to_model=diff is None, gymnasium=gym_rate,
                         std_error=(rate * (1 - rate) / episodes) ** 0.5, seconds=seconds, difference=diff)


# ---------------------------------------------------------------- the numbers of a map

def best_success(grid, max_steps, n_actions=4, slippery=True):
    """The highest probability with which any policy -- even one that changes with the step count --
    reaches the goal within ``max_steps`` steps from the start: backward induction over the
    transition table of :class:`sw.env.GridWorld` (exact up to floating point). No greedy table can
    do better on the hardware, whose step limit is ``max_steps``."""
    env = GridWorld(grid, n_actions=n_actions, slippery=slippery, max_steps=max_steps)
    goal = grid.tiles.reshape(-1) == Tile.E
    nxt = env.next_state[:, env.slip]                    # [state, chosen action, slip draw] -> next state
    v = np.zeros(env.n_states)                           # success probability with k steps left
    for _ in range(max_steps):
        q = np.where(goal[nxt], 1.0, np.where(env.terminal[nxt], 0.0, v[nxt])).mean(axis=2)
        v = np.where(env.terminal, 0.0, q.max(axis=1))
    return float(v[env.start_state])


def first_reach(records, target, window=WINDOW):
    """The number of episodes after which the success over the last ``window`` episodes is first at
    least ``target`` (a full window is needed), or None if it never is."""
    need = math.ceil(target * window - 1e-9)
    wins = np.cumsum([0] + [r.reward for r in records])
    for n in range(window, len(records) + 1):
        if wins[n] - wins[n - window] >= need:
            return n
    return None


def per_block(records, block=1000):
    """``[[episodes, success rate], ...]`` per block of ``block`` episodes (the learning curve's points)."""
    return [[n, m] for n, m in success_per_block(records, block)]


def dynamic_map():
    """The dynamic environment's second map, checked: same size as thesis4x4, goal reachable."""
    grid = parse_map("\n".join(DYNAMIC_MAP), DYNAMIC_NAME)
    cells = reachable(grid.tiles, grid.start)
    if not any(grid.tiles[c] == Tile.E for c in cells):
        raise RuntimeError(f"{DYNAMIC_NAME}: the goal is not reachable from the start")
    return grid


# ---------------------------------------------------------------- the sections

def on_chip_learning(grid, outdir, trainer_q=None, synthesis=None, episodes=LEARN_EPISODES,
                     eval_episodes=EVAL_EPISODES, gate_episodes=GATE_EPISODES, seed=LEARN_SEED, eval_seed=2022,
                     liberty=None, trainer_label="float trainer", cfg=None):
    """The "On-chip learning" section on ``grid``; returns ``(OnChipLearning, LearnResult of the hardware
    run, its LearnConfig)``.

    ``trainer_q`` is the float trainer's table (run beside the learned one); ``synthesis`` the
    learner's :class:`~qaccel.synth.SynthReport` or an object with ``result()`` giving it
    (:class:`Background`); None synthesises it here into ``outdir/synth_learn``.
    ``gate_episodes`` 0 skips the gate-level check. ``cfg`` replaces the run's
    :func:`learn_config` (``episodes`` and ``seed`` are then its own).
    """
    outdir = Path(outdir)
    cfg = cfg or learn_config(grid, episodes, seed)
    say(f"on-chip learning: {cfg.episodes} slippery episodes on the {LONG_RUN_BACKEND} learner vs the fixed-point "
        "model ...")
    result, run = compare_learning(LONG_RUN_BACKEND, grid, cfg, workdir=_mkdir(outdir / "learn" / LONG_RUN_BACKEND))
    q_float = np.asarray(result.q, dtype=np.float64) / 2.0 ** cfg.q_frac
    np.save(outdir / "learn.npy", q_float)
    success_curve(result.records, outdir / "learn.curve.png",
                  f"on-chip {'Q-learning' if cfg.algo == 'q' else 'SARSA'}, {grid.name}, slippery, "
                  f"W={cfg.q_bits} F={cfg.q_frac} ({run.backend} records)")
    say(f"on-chip learning: the learned table, {eval_episodes} slippery episodes on the inference hardware "
        "and in Gymnasium ...")
    gym = grid.name == "thesis4x4"
    learned = policy_success(grid, q_float, "learned on chip (q / 2^F)", _mkdir(outdir / "learn" / "policy"),
                             eval_episodes, eval_seed, cfg.max_steps, gym)
    trainer = None
    if trainer_q is not None:
        trainer = policy_success(grid, np.asarray(trainer_q, dtype=np.float64), trainer_label,
                                 _mkdir(outdir / "learn" / "trainer_policy"), eval_episodes, eval_seed,
                                 cfg.max_steps, gym)
    if synthesis is None:
        say("on-chip learning: synthesis of the learner (Yosys, OSU018, OpenSTA) ...")
        synthesis = synthesize_learner(grid, cfg, outdir / "synth_learn", liberty=liberty)
    elif hasattr(synthesis, "result"):
        say("on-chip learning: waiting for the learner's synthesis ...")
        synthesis = synthesis.result()
    gate = None
    if gate_episodes:
        say(f"on-chip learning: {gate_episodes} episodes on the learner's OSU018 netlist vs the model ...")
        gcfg = replace(cfg, episodes=gate_episodes)
        _, gate = compare_learning("gate", grid, gcfg, netlist=synthesis.netlist,
                                   workdir=_mkdir(outdir / "learn" / "gate"))
    depth = MemMap(grid.rows, grid.cols).depth
    fmax = synthesis.timing.fmax_mhz
    upc = run.steps / run.cycles
    section = OnChipLearning(
        config=cfg.as_dict(), states=grid.n_states, run=run, qtable="learn.npy", curve="learn.curve.png",
        success_per_1000=per_block(result.records), learned_policy=learned, trainer_policy=trainer,
        best_success=best_success(grid, cfg.max_steps, cfg.n_actions),
        throughput=LearnThroughput(steps=run.steps, cycles=run.cycles, bubbles=run.bubbles, depth=depth,
                                   updates_per_cycle=upc, fmax_mhz=fmax,
                                   updates_per_second=None if fmax is None else upc * fmax * 1e6),
        synthesis=synthesis, gate=gate)
    return section, result, cfg


def dynamic_environment(first_q, first_cfg, outdir, episodes=DYNAMIC_EPISODES, target=TARGET_SUCCESS,
                        window=WINDOW):
    """The dynamic environment on hardware: :func:`dynamic_map` learned on from ``first_q`` (the
    first run's final integer table) and from zero, both on the iverilog learner against the
    model, with ``first_cfg``'s counter widths (the same chip). Returns a :class:`DynamicEnvironment`."""
    outdir = Path(outdir)
    grid = dynamic_map()
    cfg = learn_config(grid, episodes, first_cfg.seed, episode_bits=max(first_cfg.episode_bits, bits_for(episodes)))
    say(f"dynamic environment: {grid.name}, {episodes} episodes learning on from the first table ...")
    cont, cont_run = compare_learning(LONG_RUN_BACKEND, grid, cfg, np.asarray(first_q), start_table="thesis4x4's table",
                                      workdir=_mkdir(outdir / "dynamic" / "continued"))
    say(f"dynamic environment: {grid.name}, {episodes} episodes learning from zero ...")
    zero, zero_run = compare_learning(LONG_RUN_BACKEND, grid, cfg, workdir=_mkdir(outdir / "dynamic" / "scratch"))
    best = best_success(grid, cfg.max_steps, cfg.n_actions)
    goal = min(target, best)
    dyn = DynamicEnvironment(
        map_name=grid.name, letters=grid.letters(), window=window, target=goal, best_success=best,
        continued=cont_run, scratch=zero_run,
        continued_episodes=first_reach(cont.records, goal, window),
        scratch_episodes=first_reach(zero.records, goal, window),
        continued_per_1000=per_block(cont.records), scratch_per_1000=per_block(zero.records),
        curve="dynamic.curve.png")
    plot_dynamic(cont.records, zero.records, goal, window, outdir / dyn.curve, grid.name)
    return dyn


def sliding(records, window):
    """``(episodes, success over the last window)`` for every full window."""
    wins = np.cumsum([0] + [r.reward for r in records])
    n = np.arange(window, len(records) + 1)
    return n, (wins[n] - wins[n - window]) / window


def plot_dynamic(continued, scratch, target, window, path, name):
    """PNG of the sliding-window success of both runs of the dynamic environment."""
    # matplotlib inside the function, as in sw/plots.py: `qaccel synth --learn` imports this module, and
    # matplotlib would add about half a second to every `qaccel --help`.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for records, label in ((continued, "learning on from thesis4x4's table"), (scratch, "from zero")):
        if len(records) >= window:
            ax.plot(*sliding(records, window), label=label)
    ax.axhline(target, color="#777777", linestyle="--", linewidth=1, label=f"target {target:.2f}")
    ax.set_xlabel("episodes")
    ax.set_ylabel(f"success over the last {window} episodes")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"dynamic environment {name}, on-chip (hardware records)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.14, top=0.9)
    fig.savefig(path)


def _mkdir(path):
    Path(path).mkdir(parents=True, exist_ok=True)
    return path
