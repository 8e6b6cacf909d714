"""``report.json`` and ``report.md``: the flow's numbers, beside the thesis's.

The dataclasses here are the report's schema: :func:`qaccel.flow.run.run_flow`
fills a :class:`FlowReport`, :func:`write_report` writes it as JSON
(:func:`dataclasses.asdict`) and renders ``report.md`` from it;
:func:`summary` is the ten-second version printed at the end of
``qaccel flow``; :func:`synth_markdown` is ``report.md`` of ``qaccel synth``, and
:func:`learner_synth_markdown` that of ``qaccel synth --learn``. The on-chip learning
sections' schema and Markdown are in :mod:`qaccel.report.learn`.
"""

import json
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path

from qaccel.report.arch import Architectures, architectures_section, static_lines, static_summary, variants_summary
from qaccel import toolchain
from qaccel import thesis
from qaccel.report.ecc import EccCosts, campaign_lines, cost_lines
from qaccel.report.learn import (DynamicEnvironment, OnChipLearning, dynamic_markdown, learning_markdown, summary_lines)
from qaccel.report.learn import differences as learning_differences
from qaccel.report.learn import learning_equal_to_model, learning_runs
from qaccel.report.paths import PathPlanning, paths_markdown
from qaccel.pictures.report_md import differences as picture_differences
from qaccel.pictures.report_md import learner_markdown, picture_runs, table_markdown, thesis_markdown
from qaccel.record import Record
from qaccel.report.table import format_records

#: The hardware backends, in the order the flow runs them.
HARDWARE_BACKENDS = ("amaranth", "iverilog", "gate")
#: The backend of the flow's long statistical runs (the 10,000-episode Fig 3.9 check, the learning
#: runs): the generated Verilog compiled by Verilator, about 1,000x Icarus (bench/sim_speed.py);
#: Icarus stays the second simulator of every short check.
LONG_RUN_BACKEND = "verilator"

#: Thesis Table 4.3 rows that correspond to one of our blocks (hand layout, 180 nm).
THESIS_BLOCKS = {
    "env_sram": ("256bit SRAM (SRAM1)", thesis.TABLE_4_3_UM2["256bit SRAM"]),
    "action_sram": ("256bit SRAM (SRAM2)", thesis.TABLE_4_3_UM2["256bit SRAM"]),
    "step_counter": ("8bit Counter", thesis.TABLE_4_3_UM2["8bit Counter"]),
    "episode_counter": ("8bit Counter", thesis.TABLE_4_3_UM2["8bit Counter"]),
    "cmp_step_limit": ("8bit Comparator", thesis.TABLE_4_3_UM2["8bit Comparator"]),
    "cmp_last_episode": ("8bit Comparator", thesis.TABLE_4_3_UM2["8bit Comparator"]),
    "coord_unit": ("2bit Adder + 2bit Full Subtractor (ADD/SUB)",
                   thesis.TABLE_4_3_UM2["2bit Adder"] + thesis.TABLE_4_3_UM2["2bit Full Subtractor"]),
}

#: Published FPGA Q-learning accelerators (training throughput, samples/s).
OTHERS = {"QTAccel (FPGA, training)": 180e6, "Spanò et al. (FPGA, training)": 222e6}


# ---------------------------------------------------------------- the schema

@dataclass
class MapInfo:
    name: str
    rows: int
    cols: int
    start: list
    letters: list


@dataclass
class QTableInfo:
    """Where the Q-table came from: ``source`` is ``"trained"`` (then the training fields are
    set) or the file given (then ``order`` is its column order)."""

    source: str
    order: str | None = None
    file: str | None = None
    seconds: float | None = None
    episodes: int | None = None
    seed: int | None = None
    steps: int | None = None
    avg_reward_per_1000: list | None = None  # [[episodes, mean return], ...]
    curve: str | None = None
    path_plot: str | None = None


@dataclass
class BackendRun:
    """One run of a hardware backend, compared with the model: ``equal_to_model`` is the result
    of that comparison and ``difference`` names the first differing record (None if equal)."""

    episodes: int
    equal_to_model: bool
    cycles: int | None
    seconds: float
    steps: int
    success: float
    difference: str | None = None


@dataclass
class SimulationSummary:
    """Every backend run of the flow: backend -> run label -> :class:`BackendRun`, and the
    records of the greedy run (amaranth backend)."""

    amaranth: dict
    iverilog: dict
    gate: dict
    greedy_records: list

    def runs(self):
        """``(backend, label, BackendRun)`` for every run, in the order the flow ran them."""
        return [(b, label, r) for b in HARDWARE_BACKENDS for label, r in getattr(self, b).items()]


@dataclass
class VerilogInfo:
    dir: str
    files: list
    lint: str
    lint_command: str


@dataclass
class RecordTable:
    """A thesis table reproduced on the amaranth backend, and the thesis's own rows."""

    records: list  # as dicts
    cycles: int | None
    thesis: list   # (last tile, steps, reward) per episode
    equal_to_model: bool
    difference: str | None = None


@dataclass
class SlipperySuccess:
    episodes: int
    hardware: float
    model: float
    hardware_equals_model: bool
    gymnasium: float
    std_error: float
    hardware_cycles: int
    hardware_seconds: float
    seed: int
    difference: str | None = None
    backend: str = LONG_RUN_BACKEND


@dataclass
class ThesisReproduction:
    table_3_3: RecordTable
    table_3_2: RecordTable
    slippery_success: SlipperySuccess


@dataclass
class GreedyTiming:
    steps: int
    cycles: int
    hardware_seconds: float
    python_model_seconds: float


@dataclass
class Speed:
    fmax_mhz_asic: float
    steps_per_second: float
    greedy_5_episodes: GreedyTiming


@dataclass
class FlowReport:
    """``report.json`` of ``qaccel flow``; ``image`` is ``image.json`` (:func:`qaccel.pack.pack`'s meta)."""

    map: MapInfo
    qtable: QTableInfo
    image: dict
    simulation: SimulationSummary
    verilog: VerilogInfo
    synthesis: object  # qaccel.synth.SynthReport
    thesis: ThesisReproduction | None
    speed: Speed
    seconds: float
    learning: OnChipLearning | None = None   # qaccel.flow.learn: thesis4x4 only
    dynamic: DynamicEnvironment | None = None
    pictures: object = None                  # qaccel.pictures.flow_pictures.FlowPictures
    ecc: str = "none"                        # the memory code of every inference artefact (--ecc)
    faults: list | None = None               # qaccel flow --ecc: qaccel.runs.faults.Campaign of each code and flip count
    architectures: Architectures | None = None   # the static, pipelined and two-agent variants
    ecc_costs: EccCosts | None = None        # qaccel flow --ecc: the inference top under every memory code
    paths: PathPlanning | None = None        # the greedy path from every free cell (docs/spec.md section 11.4)

    def differences(self):
        """``(where, difference)`` for every comparison with the model that failed."""
        out = [(f"{b} backend, {label} run", r.difference) for b, label, r in self.simulation.runs()
               if not r.equal_to_model]
        if self.thesis is not None:
            for name, t in (("Table 3.3", self.thesis.table_3_3), ("Table 3.2", self.thesis.table_3_2)):
                if not t.equal_to_model:
                    out.append((f"amaranth backend, thesis {name}", t.difference))
            ss = self.thesis.slippery_success
            if not ss.hardware_equals_model:
                out.append((f"{ss.backend} backend, thesis Fig 3.9 {ss.episodes} slippery episodes", ss.difference))
        if self.architectures is not None:
            out += self.architectures.differences()
        out += [(f"fault campaign, ecc {c.ecc}, {c.bits}-bit upsets", f"{c.unexpected} unexpected outcomes: "
                 f"{c.problems[0] if c.problems else ''}") for c in self.faults or [] if c.unexpected]
        return out + learning_differences(self.learning, self.dynamic) + picture_differences(self.pictures)

    @property
    def equal_to_model(self):
        """True if every comparison with the model in this report found the same records."""
        return not self.differences()


# ---------------------------------------------------------------- metrics.json

def thesis_metrics(th):
    """``qaccel__thesis__*`` of the thesis reproduction ``th`` (a :class:`ThesisReproduction`)."""
    ss = th.slippery_success
    return {"qaccel__thesis__slippery_success": ss.hardware, "qaccel__thesis__gymnasium_success": ss.gymnasium,
            "qaccel__thesis__equal_to_model": ss.hardware_equals_model}


def flow_metrics(rep):
    """The figures of ``metrics.json`` that need the whole :class:`FlowReport` ``rep``: every comparison
    with the model (all equal, how many, how many differ), the flow's wall time, and, with the learning
    sections, whether every learner run (the dynamic environment's too) equals the model."""
    compared = (len(rep.simulation.runs()) + (3 if rep.thesis is not None else 0)  # + Tables 3.3, 3.2, Fig 3.9
                + learning_runs(rep.learning, rep.dynamic) + picture_runs(rep.pictures))
    m = {"qaccel__backends__equal_to_model": rep.equal_to_model, "qaccel__backend_runs__count": compared,
         "qaccel__backend_runs__mismatch__count": len(rep.differences()), "qaccel__flow__seconds": rep.seconds}
    if rep.learning is not None:
        m["qaccel__learn__equal_to_model"] = learning_equal_to_model(rep.learning, rep.dynamic)
    return m


# ---------------------------------------------------------------- report.md

def _fmt(x, digits=3):
    return "n/a" if x is None else f"{x:,.{digits}f}"


def _yes(ok):
    return "yes" if ok else "NO"


def _records_md(records, thesis_rows):
    lines = ["| Episode | Last tile | Steps | Reward | thesis: last tile | steps | reward |",
             "|---|---|---|---|---|---|---|"]
    for r, t in zip(records, thesis_rows):
        lines.append(f"| {r['episode']} | {r['last_tile']} | {r['steps']} | {r['reward']} | {t[0]} | {t[1]} | {t[2]} |")
    return "\n".join(lines)


def _area_section(syn, arch=None):
    asic = syn.asic
    out = ["## Area: OSU018 180 nm standard cells", "",
           f"Mapping: `{asic.mapping}`, ABC script `{asic.abc_script}`. Memories: {asic.memories}.", "",
           "| block | cells | flip-flops | area µm² | thesis Table 4.3 (hand layout) |", "|---|---|---|---|---|"]
    for name, b in sorted(asic.blocks.items(), key=lambda kv: -kv[1].area_um2):
        t = THESIS_BLOCKS.get(name)
        ref = f"{t[0]}: {t[1]:,.0f} µm²" if t else ""
        out.append(f"| {name} | {b.cells} | {b.flip_flops} | {b.area_um2:,.0f} | {ref} |")
    out += [f"| **total** | {asic.total_cells} | {asic.total_flip_flops} | **{asic.total_um2:,.0f}** "
            f"(= {asic.total_mm2:.4f} mm²) | chip: {thesis.CHIP_AREA_MM2} mm² with pads |", "",
            f"With fanout buffer trees for STA: {asic.flat_total_um2:,.0f} µm². "
            f"Transistor estimate (Yosys `stat -tech cmos`): {syn.transistors.total:,}.", ""]
    return out + static_lines(syn, arch and arch.static) + architectures_section(syn, arch)


def _timing_section(timing):
    out = ["## Timing (OpenSTA, typical corner)", ""]
    if timing.fmax_mhz is None:
        return out + [f"No constrained timing path ({timing.note}).", ""]
    return out + [
        f"Critical path: `{timing.startpoint}` -> `{timing.endpoint}`, "
        f"{timing.arrival_ns:.3f} ns data arrival, {timing.logic_levels} cell levels; "
        f"minimum period {timing.min_period_ns:.3f} ns, **Fmax {timing.fmax_mhz:.1f} MHz** "
        f"(thesis clock: {thesis.CLOCK_MHZ} MHz). Clock {timing.clock}, wire load {timing.wire_load}, "
        f"inputs driven by {timing.input_driving_cell}.", ""]


def _fpga_section(fpgas):
    out = ["## FPGA (Yosys + nextpnr)", "",
           "| device | LUTs | flip-flops | block RAM | LUT RAM | Fmax MHz | memories | I/O |",
           "|---|---|---|---|---|---|---|---|"]
    for f in fpgas:
        mems = ", ".join(sorted({x.mapped_to for x in f.memories})) or "-"
        out.append(f"| {f.device} | {f.luts_design} | {f.ffs_design} | {f.brams} | {f.lutram} | "
                   f"{_fmt(f.fmax_mhz, 1)} | {mems} | {f.io_mode} |")
    return out + ["", "LUTs and flip-flops are the design's own (a serial I/O wrapper, where the package has too "
                  "few pins, is counted apart in report.json).", ""]


def synthesis_sections(syn, arch=None, costs=None):
    """Markdown lines for a :class:`qaccel.synth.SynthReport`: area per block beside thesis
    Table 4.3, the cost of the dynamic blocks and the other tops (``arch``, an
    :class:`~qaccel.report.arch.Architectures`, if measured), timing, FPGA, and the memory codes'
    cost (``costs``, an :class:`~qaccel.report.ecc.EccCosts`; without it, ``syn.ecc_costs``, which
    ``qaccel synth --ecc`` fills)."""
    out = []
    if syn.asic is not None:
        out += _area_section(syn, arch) + _timing_section(syn.timing)
    if syn.fpga:
        out += _fpga_section(syn.fpga)
    if costs is not None:
        out += costs.lines()
    elif getattr(syn, "ecc_costs", None):
        out += cost_lines(syn.ecc_costs, "learner" if syn.design.component == "QLearner" else "accelerator")
    return out


def methods_section():
    """Markdown lines: where qaccel's methods differ from the thesis's."""
    return ["## Where the methods differ from the thesis", "",
            "- The thesis laid out its cells by hand in Electric (with a pad ring: 40 pins, 25 mm²); qaccel maps "
            "to the OSU018 standard-cell library without pads, placement or wires. Areas are cell areas only.",
            "- The thesis used 256-bit SRAM macros; qaccel's memories are flip-flops and multiplexers "
            "(no SRAM compiler in this flow), sized to the map. The value field of a policy word is stored by "
            "the RTL but read by nothing in the datapath, so Yosys removes those bits: the synthesised policy "
            "memory holds the action bits only.",
            "- Timing is OpenSTA at the library's typical corner with an ideal clock and no wire load: "
            "optimistic next to a laid-out chip.",
            "- The thesis tested greedily only; qaccel adds the PRNG, epsilon-greedy and slippery blocks (thesis "
            "future work) and reports their cost in the block table (`prng`, `policy`, `slip`).", ""]


def synth_markdown(syn, title):
    """``report.md`` of ``qaccel synth``: the synthesis sections and the method notes."""
    return "\n".join([f"# {title}", ""] + synthesis_sections(syn) + methods_section() + toolchain.markdown())


def learner_synth_markdown(syn, title, agents=1, sections=(), learner="classic"):
    """``report.md`` of ``qaccel synth --learn``: the synthesis sections of :mod:`qaccel.report.flow`,
    ``sections`` (more markdown lines: the pipelined learner's SRAM macro model, :mod:`qaccel.report.sram`)
    and the learner's method notes (``agents`` 8: the eight-learner top of docs/spec.md section 9.7;
    ``learner`` "pipelined": the pipelined learner of section 9.9)."""
    if learner == "pipelined":
        notes = [
            "- The pipelined learner (`PipelinedLearner`, docs/spec.md section 9.9): the step loop takes at most "
            "one step a cycle; the update runs in its own pipeline; in exact mode a step waits while its row has "
            "an update in flight, so updates per cycle depends on the run (`bench/learners.py` measures it).",
            "- Its Q table and environment are synchronous one-read one-write memories (block RAM on an FPGA); "
            "here they are flip-flops and multiplexers, and the section above models them as SRAM macros, apart "
            "from the cell area (docs/sram.md)."]
    elif agents == 1:
        notes = [
            "- The learner (`QLearner`, docs/spec.md section 9) takes one step and applies one exact Q update per "
            "cycle; cycles without a step (bubbles) and the policy write-back are counted in `qaccel flow`, which "
            "measures updates per cycle on a hardware run (docs/spec.md section 9.6).",
            "- The Q memory (one row of n_actions W-bit values per cell, two write ports, one asynchronous read) "
            "and the policy memory are flip-flops and multiplexers: there is no SRAM macro in this flow."]
    else:
        notes = [
            f"- The eight-learner top (`EightLearners`, docs/spec.md section 9.7): {agents} independent "
            "learners (Q-learning or SARSA) in an eight-stage register ring, each a step every eighth cycle, together one exact "
            "update per cycle; `qaccel flow` measures updates per cycle on a hardware run.",
            f"- The Q banks ({agents} memories, one per learner, each a row read and an entry write a cycle) "
            "are synthesised as flip-flops; the section above models them as SRAM macros, apart from the cells "
            "(docs/sram.md)."]
    return "\n".join([f"# {title}", ""] + synthesis_sections(syn) + list(sections) + ["## Notes", ""] + notes + [
        "- Areas are OSU018 cell areas without placement, wires or pads; Fmax is OpenSTA at the typical "
        "corner with an ideal clock and no wire load.", ""] + toolchain.markdown())


def _backends_section(rep):
    out = ["## Backends against the model", "",
           "| backend | run | episodes | equal to model | cycles |", "|---|---|---|---|---|"]
    for backend, label, r in rep.simulation.runs():
        out.append(f"| {backend} | {label} | {r.episodes} | {_yes(r.equal_to_model)} | {r.cycles} |")
    diffs = rep.differences()
    if diffs:
        out += ["", "**Differences from the model** (the flow exits with status 1):", ""]
        out += [f"- {where}: {diff}" for where, diff in diffs]
    v = rep.verilog
    return out + ["", f"Verilog: `{', '.join(v.files)}` in `verilog/`; `{v.lint_command}`: {v.lint}.", ""]


def _thesis_section(th):
    ss = th.slippery_success
    same = "record for record equal" if ss.hardware_equals_model else f"NOT equal: {ss.difference}"
    return ["## Thesis reproduction (Fig 3.9 Q-table)", "",
            "Table 3.3 form: greedy policy, deterministic moves, from the gateware (amaranth backend). "
            "The thesis's five identical rows come back as five identical rows; the row itself differs "
            "(see `docs/thesis.md`: no reading of Fig 3.9 ends on an obstacle after 5 steps).", "",
            _records_md(th.table_3_3.records, th.table_3_3.thesis), "",
            "Table 3.2 form: the same policy with slippery moves (docs/spec.md section 7 PRNG, seed "
            f"{ss.seed}), now from hardware. Mixed outcomes, as in the thesis's Python test.", "",
            _records_md(th.table_3_2.records, th.table_3_2.thesis), "",
            f"Slippery success over {ss.episodes:,} episodes: hardware (generated Verilog, {ss.backend} backend, "
            f"bit-exact) **{ss.hardware:.4f}**, model {ss.model:.4f} ({same}), "
            f"Gymnasium FrozenLake-v1 {ss.gymnasium:.4f}; standard error {ss.std_error:.4f}. "
            f"The hardware took {ss.hardware_cycles:,} clock cycles.", ""]


def _speed_section(sp):
    g5 = sp.greedy_5_episodes
    out = ["## Speed", "",
           f"One step per clock cycle: at the ASIC Fmax that is {sp.steps_per_second / 1e6:,.0f} M steps/s.", "",
           "| | 5 greedy episodes | |", "|---|---|---|",
           f"| thesis, Python | {thesis.PYTHON_TIME_S * 1e3:.2f} ms | Table 3.5 |",
           f"| thesis, Verilog at 62.5 MHz | {thesis.VERILOG_TIME_S * 1e9:.0f} ns | Table 3.5 |",
           f"| qaccel model (Python) | {g5.python_model_seconds * 1e3:.2f} ms | {g5.steps} steps, measured in this run |",
           f"| qaccel hardware at {sp.fmax_mhz_asic:.1f} MHz | {g5.hardware_seconds * 1e9:,.0f} ns | "
           f"{g5.cycles} cycles (steps + 2) / Fmax |", "",
           "The thesis's 30 ns at 62.5 MHz is under 2 cycles, fewer than the 25 steps of its own Table 3.3, "
           "so it cannot be the time of five episodes; ours is cycles counted in simulation divided by Fmax.", "",
           "| accelerator | rate |", "|---|---|",
           f"| qaccel (inference steps, ASIC Fmax) | {sp.steps_per_second / 1e6:,.0f} M steps/s |"]
    out += [f"| {name} | {rate / 1e6:,.0f} M samples/s |" for name, rate in OTHERS.items()]
    return out + ["", "The FPGA accelerators count training samples (a Q update each); qaccel's accelerator "
                  "here runs a trained policy (inference), so the rates measure different work. The on-chip "
                  "learner's updates per second, the figure that compares with theirs, are in the section "
                  "\"On-chip learning\" (thesis4x4).", ""]


def markdown(rep):
    """``report.md`` of ``qaccel flow``, from a :class:`FlowReport`."""
    m, q, im = rep.map, rep.qtable, rep.image
    out = [f"# qaccel report: {m.name} ({m.rows}x{m.cols}, {im['n_actions']} actions)", "",
           "Generated by `qaccel flow`. Every hardware backend below was compared record for record "
           "with the software reference model (`sw/model.py`); a difference is marked NO, named below the "
           "table, and makes the flow exit with status 1.", ""]
    if q.source == "trained":
        out += [f"Q-table: trained here, {q.episodes} slippery episodes, seed {q.seed}, "
                f"{q.steps:,} steps in {q.seconds:.1f} s (curve `{q.curve}`; its policy map and episodes on the "
                "accelerator are in the pictures section). "
                f"Average reward of the last 1000 episodes: {q.avg_reward_per_1000[-1][1]:.3f}.", ""]
    else:
        out += [f"Q-table: `{q.source}` ({q.order} column order).", ""]
    out += [f"Memory images: {im['depth']} words, {im['word_bits']}-bit policy words (V={im['value_bits']}, "
            f"F={im['frac_bits']}), {im['saturated_rows']} saturated rows, worst quantisation error "
            f"{im['max_quant_error']:.2g}.", ""]
    out += _backends_section(rep)
    out += table_markdown(rep.pictures)
    if rep.thesis is not None:
        out += _thesis_section(rep.thesis)
        out += thesis_markdown(rep.pictures)
    out += paths_markdown(rep.paths)
    out += synthesis_sections(rep.synthesis, rep.architectures, rep.ecc_costs)
    if rep.faults:
        out += campaign_lines(rep.faults) + [
            f"Every inference artefact above (simulations, Verilog, netlists) has the code `{rep.ecc}`; the "
            "on-chip learning sections run the learner without one (`qaccel learn --ecc`, `qaccel synth --learn "
            "--ecc` measure it).", ""]
    out += _speed_section(rep.speed)
    if rep.learning is not None:
        out += learning_markdown(rep.learning, rep.synthesis.asic.total_um2, rep.synthesis.timing.fmax_mhz)
        out += learner_markdown(rep.pictures)
    if rep.dynamic is not None:
        out += dynamic_markdown(rep.dynamic)
    out += methods_section() + toolchain.markdown()
    return "\n".join(out)


def summary(rep, outdir):
    """The lines ``qaccel flow`` prints at the end."""
    syn, sim = rep.synthesis, rep.simulation
    lines = [f"qaccel flow: {rep.map.name} -> {outdir}",
             f"  backends model = amaranth = iverilog = gate: {_yes(rep.equal_to_model)}"]
    lines += [f"    {where}: {diff}" for where, diff in rep.differences()]
    greedy = [Record.from_dict(r) for r in sim.greedy_records]
    lines.append(f"  greedy, deterministic, 5 episodes: {format_records(greedy).splitlines()[-1]}")
    sl = sim.amaranth["slippery"]
    lines.append(f"  slippery, {sl.episodes} episodes: success rate {sl.success:.4f}")
    if rep.thesis is not None:
        ss = rep.thesis.slippery_success
        lines.append(f"  thesis Fig 3.9, {ss.episodes} slippery episodes: hardware {ss.hardware:.4f} "
                     f"{'=' if ss.hardware_equals_model else '!='} model {ss.model:.4f}, "
                     f"Gymnasium {ss.gymnasium:.4f}")
    asic = syn.asic
    lines.append(f"  area (OSU018 180 nm cells): {asic.total_um2:,.0f} um2 = {asic.total_mm2:.4f} mm2 "
                 f"(thesis chip {thesis.CHIP_AREA_MM2} mm2 with pads)")
    lines.append(f"  Fmax (OpenSTA): {_fmt(syn.timing.fmax_mhz, 1)} MHz (thesis {thesis.CLOCK_MHZ} MHz); "
                 f"{rep.speed.steps_per_second / 1e6:,.0f} M steps/s")
    lines += static_summary(syn, rep.architectures and rep.architectures.static)
    for f in syn.fpga:
        lines.append(f"  {f.device}: {f.luts_design} LUTs, {f.ffs_design} FFs, Fmax {_fmt(f.fmax_mhz, 1)} MHz")
    lines += variants_summary(rep.architectures)
    for c in rep.faults or []:
        lines.append(f"  faults, ecc {c.ecc}, {c.bits}-bit: {c.injected} upsets: "
                     + ", ".join(f"{k} {100 * c.rates.get(k, 0):.1f} %" for k in ("masked", "corrected", "detected",
                                                                                   "silent"))
                     + (f"; {c.unexpected} UNEXPECTED" if c.unexpected else ""))
    lines += summary_lines(rep.learning, rep.dynamic)
    if rep.pictures is not None:
        lines.append(f"  pictures (policy maps, hardware episodes, visits, waveforms + VCD): {outdir}/pictures "
                     f"({rep.pictures.seconds:.1f} s)")
    lines.append(f"  report: {Path(outdir) / 'report.md'} ({rep.seconds:.0f} s)")
    return "\n".join(lines)


def write_json(path, obj):
    """A dataclass (or JSON data) to ``path`` as indented JSON."""
    Path(path).write_text(json.dumps(asdict(obj) if is_dataclass(obj) else obj,
                                     indent=1, default=str) + "\n")


def write_report(rep, outdir):
    """``report.json``, ``report.md`` and ``summary.txt`` (the lines ``qaccel flow`` prints, which
    ``scripts/figures.py --summary`` checks the README's copy against) of a :class:`FlowReport`."""
    outdir = Path(outdir)
    write_json(outdir / "report.json", rep)
    (outdir / "report.md").write_text(markdown(rep) + "\n")
    (outdir / "summary.txt").write_text(summary(rep, outdir) + "\n")
