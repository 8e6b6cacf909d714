"""The on-chip learning sections of ``report.json`` and ``report.md``, and the learner's synthesis report.

:mod:`qaccel.flow.learn` fills an :class:`OnChipLearning` and a
:class:`DynamicEnvironment`; :class:`qaccel.report.flow.FlowReport` carries them
(``learning``, ``dynamic``), and :func:`learning_markdown`,
:func:`dynamic_markdown` and :func:`summary_lines` render them.
"""

from dataclasses import dataclass

from qaccel.report.eight import eight_markdown, eight_summary

#: Published FPGA Q-learning accelerators, as they report themselves (training throughput).
PUBLISHED = [
    ("QTAccel (Meng et al., IPDPSW 2020)", "FPGA", "180 M samples/s", "Q-learning and SARSA",
     "states that its pipeline handles the dependencies between consecutive updates; one sample per cycle"),
    ("Spanò et al. (IEEE Access 2019)", "FPGA (Zynq UltraScale+ ZCU106)", "222 M samples/s",
     "Q-learning (SARSA with minor changes)", "8x4 Q-matrix, 8-bit values; 93 M samples/s at 256x16, 32 bits"),
    ("FAQ (Rothmann and Porrmann, ASAP 2022)", "FPGA (Ultra96-V2)", "211-300 MHz", "Q-learning",
     "16 to 262,144 states, configurable Q width and pipeline depth"),
]


@dataclass
class LearnRun:
    """One on-chip learning run on a hardware backend, compared with the fixed-point model
    (:func:`qaccel.runs.learning.first_learn_difference`: records, Q-table, policy words, saturation).
    ``bubbles`` is ``cycles - steps - depth - 1`` (docs/spec.md section 9.6)."""

    backend: str
    map: str
    episodes: int
    start_table: str      # "zero" or where the starting table came from
    equal_to_model: bool
    cycles: int | None
    steps: int
    bubbles: int | None
    success: float        # fraction of the run's episodes that ended on the goal (exploration included)
    saturated: bool
    seconds: float
    difference: str | None = None


@dataclass
class PolicySuccess:
    """A table's greedy slippery success on the inference hardware (the generated Verilog on the
    ``backend``, the flow's long-run backend), its model run, and Gymnasium's FrozenLake-v1."""

    table: str
    episodes: int
    seed: int
    hardware: float
    model: float
    equal_to_model: bool
    gymnasium: float | None
    std_error: float
    seconds: float
    difference: str | None = None
    backend: str = "verilator"


@dataclass
class LearnThroughput:
    """Updates per cycle of the hardware learning run (one update per step: docs/spec.md section 9.6)
    and updates per second at the learner's OpenSTA Fmax."""

    steps: int
    cycles: int
    bubbles: int
    depth: int
    updates_per_cycle: float
    fmax_mhz: float | None
    updates_per_second: float | None


@dataclass
class OnChipLearning:
    """The flow's "On-chip learning" section (thesis4x4, its default start)."""

    config: dict            # LearnConfig.as_dict() of the hardware run
    states: int
    run: LearnRun           # the hardware learning run (the flow's long-run backend, Verilator)
    qtable: str             # the learned table q / 2^F (.npy, beside report.md)
    curve: str              # PNG of success per 1000 episodes, from the hardware's records
    success_per_1000: list  # [[episodes, success rate], ...] from the hardware's records
    learned_policy: PolicySuccess
    trainer_policy: PolicySuccess | None
    best_success: float     # dynamic programming over the map (see qaccel.flow.learn.best_success)
    throughput: LearnThroughput
    synthesis: object       # qaccel.synth.SynthReport of the learner (synth_learn/)
    gate: LearnRun | None   # a short run of the learner's netlist
    eight: object = None    # qaccel.report.eight.EightLearners: the eight-learner top (docs/spec.md 9.7)


@dataclass
class DynamicEnvironment:
    """The thesis's dynamic environment (section 5.2.2): a second map learned on from the first
    map's table, against the same learning from zero."""

    map_name: str
    letters: list
    window: int
    target: float
    best_success: float
    continued: LearnRun
    scratch: LearnRun
    continued_episodes: int | None   # episodes until the sliding-window success first reaches target
    scratch_episodes: int | None
    continued_per_1000: list
    scratch_per_1000: list
    curve: str


def differences(learning, dynamic):
    """``(where, difference)`` of every learning comparison with the model that failed."""
    out = []
    if learning is not None:
        r = learning.run
        runs = [(f"{r.backend} learner, {r.map} {r.episodes}-episode learning run", r)]
        if learning.gate is not None:
            g = learning.gate
            runs.append((f"gate-level learner, {g.map} {g.episodes}-episode learning run", g))
        out += [(where, x.difference) for where, x in runs if not x.equal_to_model]
        pols = [learning.learned_policy] + ([learning.trainer_policy] if learning.trainer_policy else [])
        out += [(f"{p.backend} backend, {p.table}, {p.episodes} slippery episodes", p.difference)
                for p in pols if not p.equal_to_model]
        e = learning.eight
        if e is not None:
            if not e.equal_to_model:
                out.append((f"{e.backend} eight-learner top, {e.runs} runs of {e.episodes} episodes", e.difference))
            bp = e.best_policy
            if not bp.equal_to_model:
                out.append((f"{bp.backend} backend, {bp.table}, {bp.episodes} slippery episodes", bp.difference))
    if dynamic is not None:
        for label, x in (("learning on from the first table", dynamic.continued),
                         ("learning from zero", dynamic.scratch)):
            if not x.equal_to_model:
                out.append((f"{x.backend} learner, dynamic environment {x.map}, {label}", x.difference))
    return out


def learning_runs(learning, dynamic):
    """The number of hardware runs these sections compared with the model."""
    n = 0
    if learning is not None:
        n += 2 + (learning.gate is not None) + (learning.trainer_policy is not None) + 2 * (learning.eight is not None)
    if dynamic is not None:
        n += 2
    return n


def learning_metrics(ocl, dyn=None):
    """The figures of the on-chip learning section ``ocl`` (an :class:`OnChipLearning`; its eight learners'
    are :func:`qaccel.report.eight.eight_metrics`); ``qaccel__learn__equal_to_model`` covers the dynamic
    environment's runs ``dyn`` too, when given."""
    t, a = ocl.throughput, ocl.synthesis.asic
    m = {
        "qaccel__learn__fmax__mhz": t.fmax_mhz,
        "qaccel__learn__updates_per_cycle": t.updates_per_cycle,
        "qaccel__learn__updates_per_second": t.updates_per_second,
        "qaccel__learn__instance__area": a.total_um2,
        "qaccel__learn__flip_flop__count": a.total_flip_flops,
        "qaccel__learn__bubble__count": t.bubbles,
        "qaccel__learn__equal_to_model": learning_equal_to_model(ocl, dyn),
        "qaccel__learn__iverilog__seconds": ocl.run.seconds,
        "qaccel__learn__policy_success": ocl.learned_policy.hardware,
        "qaccel__learn__best_success": ocl.best_success,
    }
    if ocl.learned_policy.gymnasium is not None:
        m["qaccel__learn__policy_gymnasium_success"] = ocl.learned_policy.gymnasium
    if ocl.trainer_policy is not None:
        m["qaccel__learn__trainer_policy_success"] = ocl.trainer_policy.hardware
    return m


def learning_equal_to_model(ocl, dyn=None):
    """True if the learner's runs in ``ocl`` (hardware, gate level) and ``dyn`` (None: none) equal the model's."""
    runs = [ocl.run] + ([ocl.gate] if ocl.gate else []) + ([dyn.continued, dyn.scratch] if dyn else [])
    return all(r.equal_to_model for r in runs)


def dynamic_metrics(dyn):
    """The figures of the dynamic-environment section ``dyn`` (a :class:`DynamicEnvironment`)."""
    return {"qaccel__dynamic__target": dyn.target, "qaccel__dynamic__best_success": dyn.best_success,
            "qaccel__dynamic__continued__episodes": dyn.continued_episodes,
            "qaccel__dynamic__scratch__episodes": dyn.scratch_episodes}


# ---------------------------------------------------------------- report.md

def _fmt(x, digits=1):
    return "n/a" if x is None else f"{x:,.{digits}f}"


def _same(run):
    return "equal to the model" if run.equal_to_model else f"NOT equal to the model: {run.difference}"


def _run_row(label, r):
    return (f"| {label} | {r.backend} | {r.episodes:,} | {r.start_table} | {r.steps:,} | "
            f"{'n/a' if r.cycles is None else f'{r.cycles:,}'} | {r.success:.4f} | "
            f"{'yes' if r.saturated else 'no'} | {'yes' if r.equal_to_model else 'NO'} |")


def _area_lines(syn):
    a = syn.asic
    lines = ["| block | cells | flip-flops | area µm² |", "|---|---|---|---|"]
    for name, b in sorted(a.blocks.items(), key=lambda kv: -kv[1].area_um2):
        lines.append(f"| {name} | {b.cells} | {b.flip_flops} | {b.area_um2:,.0f} |")
    lines.append(f"| **total** | {a.total_cells} | {a.total_flip_flops} | **{a.total_um2:,.0f}** "
                 f"(= {a.total_mm2:.4f} mm²) |")
    return lines


def learning_markdown(ocl, inference_area_um2=None, inference_fmax_mhz=None):
    """Markdown lines of the "On-chip learning" section."""
    r, c, t, syn = ocl.run, ocl.config, ocl.throughput, ocl.synthesis
    lp, tp = ocl.learned_policy, ocl.trainer_policy
    algo = "Q-learning" if c["algo"] == "q" else "SARSA"
    out = ["## On-chip learning", "",
           f"The learner (`gateware/learn/learner.py`, `qlearner_top`) learned {r.map} itself: {r.episodes:,} "
           f"slippery episodes of {algo}, thesis Table 3.4 hyperparameters (alpha_q {c['alpha_q']}, "
           f"gamma_q {c['gamma_q']}, epsilon {c['eps0']} -> {c['eps_min']} with decay_q {c['decay_q']}), "
           f"W = {c['q_bits']}, F = {c['q_frac']}, seed {c['seed']}, step limit {c['max_steps']}, "
           f"from an all-zero table, on the {r.backend} backend (its generated Verilog, compiled by Verilator; Icarus runs the "
           "short learner checks of the test suite). "
           f"Records, final Q-table, policy memory and saturation flag: **{_same(r)}** "
           f"(`sw/learn.py`, bit for bit). The learned table is `{ocl.qtable}` (q / 2^F).", "",
           "| run | backend | episodes | start table | steps | cycles | success during learning | saturated "
           "| equal to model |", "|---|---|---|---|---|---|---|---|---|",
           _run_row("learning run", r)]
    if ocl.gate is not None:
        out.append(_run_row("gate-level check (learner's netlist)", ocl.gate))
    out += ["", "Learning curve, drawn from the hardware's own records (success rate per 1,000 episodes, "
            "exploration included):", "", f"![learning curve]({ocl.curve})", "",
            "| episodes | " + " | ".join(f"{int(n):,}" for n, _ in ocl.success_per_1000) + " |",
            "|---|" + "---|" * len(ocl.success_per_1000),
            "| success | " + " | ".join(f"{m:.3f}" for _, m in ocl.success_per_1000) + " |", ""]
    out += ["### The learned policy, run on the inference hardware", "",
            f"Each table's greedy policy for {lp.episodes:,} slippery episodes (seed {lp.seed}) on the "
            f"inference accelerator's generated Verilog on the {lp.backend} backend (bit-exact against "
            "`sw/model.py`), and "
            "in Gymnasium's FrozenLake-v1. No table can do better on this map than "
            f"{ocl.best_success:.4f}: the highest probability any policy can have of reaching the goal within "
            "the step limit (backward induction over the slippery transition table of `sw.env.GridWorld`).", "",
            "| table | hardware (Verilator) | model | equal | Gymnasium | standard error |", "|---|---|---|---|---|---|"]
    for p in [lp] + ([tp] if tp else []):
        out.append(f"| {p.table} | **{p.hardware:.4f}** | {p.model:.4f} | "
                   f"{'yes' if p.equal_to_model else 'NO'} | {_fmt(p.gymnasium, 4)} | {p.std_error:.4f} |")
    a = syn.asic
    out += ["", "### Throughput", "",
            f"One update per step; the run took {t.steps:,} steps in {t.cycles:,} cycles = steps + "
            f"{t.bubbles} bubbles + {t.depth} (policy write-back) + 1 (docs/spec.md section 9.6), so "
            f"**{t.updates_per_cycle:.5f} updates per cycle**; at the learner's OpenSTA Fmax of "
            f"{_fmt(t.fmax_mhz)} MHz that is **{_fmt(None if t.updates_per_second is None else t.updates_per_second / 1e6)}"
            " M updates/s** (cycles counted in the bit-exact simulation divided by Fmax, not silicon).", "",
            "| accelerator | technology | throughput | algorithms | notes |", "|---|---|---|---|---|",
            f"| qaccel learner (this run) | OSU018 180 nm standard cells, typical corner, no wires | "
            f"{_fmt(None if t.updates_per_second is None else t.updates_per_second / 1e6)} M updates/s at "
            f"{_fmt(t.fmax_mhz)} MHz | Q-learning and SARSA | {a.total_um2:,.0f} µm² of cells, "
            f"{ocl.states} states x {c['n_actions']} actions, W = {c['q_bits']}; every update exact, "
            "wall bumps included |"]
    e = ocl.eight
    if e is not None:
        out.append(f"| qaccel eight learners (`EightLearners`, a job of {e.runs} runs) | the same cells and corner | "
                   f"{_fmt(None if e.updates_per_second is None else e.updates_per_second / 1e6)} M updates/s at "
                   f"{_fmt(e.fmax_mhz)} MHz ({e.updates_per_cycle:.3f} updates per cycle) | Q-learning and SARSA | "
                   f"{e.area_um2:,.0f} µm² of cells; {e.runs} independent runs (seeds) of the thesis training run, "
                   "each exact and equal to its model run |")
    out += [f"| {name} | {tech} | {rate} | {algos} | {notes} |" for name, tech, rate, algos, notes in PUBLISHED]
    out += ["", "These are different technologies, reported as each source reports itself: the others are "
            "FPGA designs measured on FPGAs, qaccel is a 180 nm standard-cell netlist at the typical corner "
            "with an ideal clock and no wire load, and the state counts differ, so the rates are not a "
            "ranking. What qaccel adds is exactness: every update is the one docs/spec.md section 9.2 "
            "defines, including the read-after-write hazard of a wall bump (s' = s: the next choice reads "
            "the row being updated), resolved by forwarding without a stall (section 9.6) and checked "
            "against the model bit for bit on every backend. We have not checked how the published designs "
            "treat that case, and claim nothing about them beyond what they report.", "",
            "### The learner's synthesis (OSU018 180 nm cells, OpenSTA)", "",
            f"`synth_learn/`: {a.total_um2:,.0f} µm² ({a.total_mm2:.4f} mm²), {a.total_flip_flops} flip-flops "
            f"(the Q memory, {c['n_actions']} x {c['q_bits']} bits per "
            "state, is flip-flops and multiplexers), "
            f"Fmax {_fmt(syn.timing.fmax_mhz)} MHz, critical path "
            f"`{syn.timing.critical_path}`, {syn.timing.logic_levels} cell levels."]
    if inference_area_um2 is not None:
        out[-1] += (f" The inference accelerator above: {inference_area_um2:,.0f} µm² at "
                    f"{_fmt(inference_fmax_mhz)} MHz.")
    out += [""] + _area_lines(syn) + [""]
    if ocl.eight is not None:
        out += eight_markdown(ocl.eight, t.fmax_mhz, t.cycles, t.steps)
    return out


def dynamic_markdown(dyn):
    """Markdown lines of the "Dynamic environment" section."""
    def reached(n):
        return f"**{n:,}**" if n is not None else f"not within {dyn.continued.episodes:,}"

    c, s = dyn.continued, dyn.scratch
    return ["## Dynamic environment (thesis section 5.2.2)", "",
            f"After the run above the environment memory is rewritten with a second map of the same size, "
            f"`{dyn.map_name}` ({' / '.join(dyn.letters)}: the goal moved to {_goal(dyn.letters)}, the old "
            "goal cell a hole), and the chip learns on from the table it holds (the Q memory keeps its "
            "contents across runs, docs/spec.md section 9.6; here the first run's final table is the "
            "starting table of the second), against the same run from an all-zero table. Both use the "
            "same schedule (epsilon restarts at 1.0), seed and episodes, so the starting table is the only "
            "difference; both are checked against the model.", "",
            f"Target: a success rate of {dyn.target:.2f} over a sliding window of the last {dyn.window:,} "
            f"episodes (0.7, or the best the map allows if that is lower; the best is {dyn.best_success:.4f} "
            "here: the highest probability any policy can have of reaching the goal within the step limit, by "
            "backward induction over the slippery transition table of `sw.env.GridWorld`; no greedy table "
            "does better).", "",
            "| start table | episodes until the target | success per 1,000 episodes | equal to model |",
            "|---|---|---|---|",
            f"| {c.start_table} (learning on) | {reached(dyn.continued_episodes)} | "
            f"{', '.join(f'{m:.2f}' for _, m in dyn.continued_per_1000)} | {'yes' if c.equal_to_model else 'NO'} |",
            f"| zero | {reached(dyn.scratch_episodes)} | {', '.join(f'{m:.2f}' for _, m in dyn.scratch_per_1000)} "
            f"| {'yes' if s.equal_to_model else 'NO'} |", "",
            f"![dynamic environment]({dyn.curve})", ""]


def _goal(letters):
    for a, row in enumerate(letters):
        if "E" in row or "G" in row:
            return f"({a},{(row.index('E') if 'E' in row else row.index('G'))})"
    return "?"


def summary_lines(ocl, dyn):
    """The lines ``qaccel flow`` prints for these sections."""
    lines = []
    if ocl is not None:
        r, t, lp, a = ocl.run, ocl.throughput, ocl.learned_policy, ocl.synthesis.asic
        lines.append(f"  on-chip learning, {r.episodes} slippery episodes on {r.backend}: "
                     f"{'=' if r.equal_to_model else '!='} model"
                     + (f", gate level ({ocl.gate.episodes} episodes) {'=' if ocl.gate.equal_to_model else '!='} "
                        "model" if ocl.gate is not None else ""))
        tp = ocl.trainer_policy
        lines.append(f"    learned policy, {lp.episodes} slippery episodes on hardware: {lp.hardware:.4f} "
                     f"(Gymnasium {_fmt(lp.gymnasium, 4)}"
                     + (f"; float trainer's table {tp.hardware:.4f}" if tp else "")
                     + f"; best possible {ocl.best_success:.4f})")
        ups = None if t.updates_per_second is None else t.updates_per_second / 1e6
        lines.append(f"    learner: {a.total_um2:,.0f} um2, Fmax {_fmt(t.fmax_mhz)} MHz, "
                     f"{t.updates_per_cycle:.5f} updates/cycle, {_fmt(ups)} M updates/s")
        if ocl.eight is not None:
            lines += eight_summary(ocl.eight)
    if dyn is not None:
        def n(x):
            return f"{x:,}" if x is not None else f"not in {dyn.continued.episodes:,}"
        lines.append(f"  dynamic environment {dyn.map_name}: success {dyn.target:.2f} over {dyn.window} episodes "
                     f"after {n(dyn.continued_episodes)} episodes learning on, {n(dyn.scratch_episodes)} from zero"
                     + ("" if dyn.continued.equal_to_model and dyn.scratch.equal_to_model else " (NOT = model)"))
    return lines
