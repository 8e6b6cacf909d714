"""``qaccel flow --sweep``: the eight thesis Table 3.1 configurations side by side.

For 16, 64, 256 and 1024 states (4x4 .. 32x32 grids) with 4 and 8 actions it
synthesises the accelerator (OSU018 area, OpenSTA Fmax, optionally an FPGA),
checks a short run of the generated Verilog against the model, and writes
``sweep.json``, ``sweep.md`` and ``sweep.png`` (area, FPGA LUTs, Fmax and throughput against
states, with the thesis's and the published points; ``sweep.plot.json`` holds what it drew).
The netlist does not depend on the map's contents, only on its size, so each
configuration uses one seeded random map and Q-table.

With ``learner=True`` each row also gets the on-chip learner of that size
(:class:`SweepLearner`: W = 16, 8-bit counters). A learner whose Q memory
holds more than :data:`LEARNER_FF_BITS` bits is synthesised with the Q memory
replaced by :class:`QMemoryMacro`, a stand-in that keeps every signal the
learner drives into it: its cell area is then the logic around the memory,
and the Q memory is reported apart, as a macro of :func:`macro_um2_per_bit`
per bit (never added to the cell area).
"""

import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from amaranth.hdl import Cat, Module, Signal
from amaranth.lib import data, memory, wiring
from amaranth.lib.wiring import Out

from gateware.learn.learner import QLearner
from gateware.learn.blocks import LearnerBlocks

from qaccel.flow.ecc import inference_costs
from qaccel.flow.learner_sweep import SIDES as LEARNER_SIDES
from qaccel.flow.learner_sweep import learner_sweep, learner_sweep_md
from qaccel.flow.learner_sweep import title as learner_sweep_title
from qaccel.report.ecc import cost_metrics, sweep_lines
from qaccel.layout.outputs import layout_stage
from qaccel.layout.result import LayoutCheckFailed, layout_problems
from qaccel.backends.iverilog.learner import TOP as LEARNER_TOP
from qaccel.maps import random_map
from qaccel.memmap import MemMap
from qaccel.report.metrics import metrics_from_learner_synth, metrics_from_synth, write_metrics
from qaccel.pack import env_words, pack
from qaccel.errors import UserError
from qaccel.pictures.sweep_plots import sweep_figure
from qaccel.runconfig import RunConfig
from qaccel.runs.executor import run_here, run_tasks
from qaccel.runs.inference import BackendMismatch, first_difference, run_model, simulate
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, read_liberty, synthesize
from qaccel.tools import require
from qaccel.backends.verilog import TOP, build_top

#: The tops the sweep synthesises: (arch, agents) -- docs/spec.md sections 4.2 and 4.3.
SWEPT_TOPS = (("thesis", 1), ("pipelined", 1), ("pipelined", 2))

#: Largest synthesised cell count the sweep lays out with ``layout=True`` (qaccel layout): the
#: place-and-route time grows faster than the cells -- measured here, GrayWolf 6 s on 1,442 cells
#: and 16 minutes on 27,764 (the thesis4x4 learner), qrouter over an hour on the latter at
#: GrayWolf's packing -- so the 32x32 tops (27,000 to 34,000 cells) are skipped by default.
LAYOUT_MAX_CELLS = 12000

#: Thesis Table 3.1: (rows, cols, actions).
TABLE_3_1 = [(side, side, n) for side in (4, 8, 16, 32) for n in (4, 8)]

#: The learner of the sweep: W, and its counter widths (docs/spec.md section 9.5 defaults for short runs).
LEARNER_Q_BITS, LEARNER_COUNTER_BITS = 16, 8
#: The largest Q memory (bits: depth x actions x W) the sweep synthesises as flip-flops; a larger one
#: is a macro (see the module docstring). 8x8 with 8 actions is 64 x 8 x 16 = 8,192 bits. Measured
#: (Yosys run of the learner with a plain `strash; dretime; map` generic ABC step, 2 shared cores):
#: 4x4/4 13 s, 8x8/4 20 s, 8x8/8 34 s, 16x16/4 68 s, growing with the Q memory; the Q memory block
#: costs 259-278 um^2 per bit (the model below: 240). With the synthesis package's default generic
#: ABC script every W = 16 learner takes 25 minutes or more whatever its size (the update lanes'
#: multipliers), so this threshold is about the memory, not that.
LEARNER_FF_BITS = 8192


@dataclass
class SweepFpga:
    """One FPGA build of a configuration. ``fits`` False: place and route failed (``note`` says
    why, e.g. the thesis top's flip-flop memories exceed the iCE40 UP5K); the counts are then
    Yosys's, before place and route, and ``fmax_mhz`` is None."""

    device: str
    luts: int
    ffs: int
    fmax_mhz: float | None
    brams: int = 0
    fits: bool = True
    note: str | None = None


@dataclass
class SweepRow:
    """One configuration: its synthesis figures, and whether its generated Verilog gave the
    model's records under Icarus (``verilog_equals_model``; ``difference`` names the first
    differing record)."""

    rows: int
    cols: int
    states: int
    actions: int
    area_um2: float
    area_mm2: float
    cells: int
    flip_flops: int
    transistors: int
    fmax_mhz: float | None
    steps_per_second: float | None
    critical_path: str
    verilog_equals_model: bool
    difference: str | None
    fpga: SweepFpga | None
    learner: "SweepLearner | None" = None
    arch: str = "thesis"
    devices: list = field(default_factory=list)   # a SweepFpga per FPGA device (``fpga`` is the first)
    agents: int = 1                               # docs/spec.md section 4.3; steps per cycle stay 1
    ecc: list | None = None   # with --ecc MODE: [EccCost of no code, EccCost of MODE] (qaccel.report.ecc)
    layout: dict | None = None   # with layout=True: the place-and-route figures, or why it was skipped


@dataclass
class SweepLearner:
    """The on-chip learner of one configuration. ``q_memory`` is ``"flip-flops"`` (synthesised as
    such: ``area_um2``, ``cells`` and ``flip_flops`` include it, and ``q_memory_um2`` is its
    measured block) or ``"macro"`` (not synthesised: those figures are the learner's logic
    without it, ``fmax_mhz`` is the logic's, the macro's read and write times not included, and
    ``q_memory_um2`` is the model). ``q_memory_model_um2`` is the model in both cases, so it can
    be compared with the measured blocks."""

    q_memory: str
    q_memory_bits: int
    area_um2: float
    cells: int
    flip_flops: int
    fmax_mhz: float | None
    critical_path: str
    q_memory_um2: float
    q_memory_model_um2: float
    seconds: float


class QMemoryMacro(wiring.Component):
    """A synthesis stand-in for the learner's Q memory as a macro: the interface of
    :class:`gateware.learn.qtable_memory.QTableMemory` (``rd``, ``wr_a``, ``wr_b``), but one row of
    storage. Every address, data and enable bit the learner drives into it reaches its output (the
    addresses folded in by parity), so synthesis keeps all the learner's logic around a memory;
    the stand-in's own cells are not counted (``QMemoryMacro`` is the ``q_memory`` block)."""

    def __init__(self, rows, cols, n_actions, q_bits, init=None):
        self.memmap = MemMap(rows, cols)
        self.n_actions, self.q_bits = n_actions, q_bits
        self.layout = data.ArrayLayout(q_bits, n_actions)
        ab = self.memmap.addr_bits
        super().__init__({
            "rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.layout)),
            "wr_a": Out(memory.WritePort.Signature(addr_width=ab, shape=self.layout, granularity=1)),
            "wr_b": Out(memory.WritePort.Signature(addr_width=ab, shape=self.layout, granularity=1)),
        })

    def elaborate(self, platform):
        m = Module()
        w, n = self.q_bits, self.n_actions
        row = [Signal(w, name=f"row{k}") for k in range(n)]
        for port in (self.wr_b, self.wr_a):  # wr_a last: it wins, as the ports never write the same entry
            fold = port.addr.xor().replicate(w)
            for k in range(n):
                with m.If(port.en[k]):
                    m.d.sync += row[k].eq(port.data.as_value()[k * w:(k + 1) * w] ^ fold)
        m.d.comb += self.rd.data.eq(Cat(*row) ^ self.rd.addr.xor().replicate(w * n))
        return m


def macro_um2_per_bit(liberty=None):
    """The area model of a Q memory macro, per bit, from the liberty's cell areas: a flip-flop
    memory as Yosys builds one for these ports -- one DFFPOSX1 to store the bit, two MUX2X1 to
    select it or a write port's data (the library's flip-flop has no enable), and one MUX2X1 of the
    read tree (a 2^k-to-1 tree has 2^k - 1 of them per output bit). Address decoders and buffers
    are left out. OSU018: 96 + 3 x 48 = 240 um^2 per bit."""
    cells = read_liberty(liberty or require("osu018-liberty"))
    return cells["DFFPOSX1"].area + 3 * cells["MUX2X1"].area


def sweep_learner(grid, n_actions, outdir, liberty=None, ff_bits=LEARNER_FF_BITS):
    """Synthesise the learner for ``grid``'s size into ``outdir`` (its own ``metrics.json`` there);
    the Q memory as flip-flops up to ``ff_bits`` bits, else as a :class:`QMemoryMacro`."""
    depth = MemMap(grid.rows, grid.cols).depth
    bits = depth * n_actions * LEARNER_Q_BITS
    macro = bits > ff_bits
    blocks = LearnerBlocks(q_memory=QMemoryMacro) if macro else LearnerBlocks()
    learner = QLearner(grid.rows, grid.cols, n_actions, LEARNER_Q_BITS, episode_bits=LEARNER_COUNTER_BITS,
                       step_bits=LEARNER_COUNTER_BITS, env_init=env_words(grid), trace=False, blocks=blocks)
    rep = synthesize(learner, LEARNER_TOP, outdir, liberty=liberty, generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
    write_metrics(Path(outdir) / "metrics.json", metrics_from_learner_synth(rep))
    asic, timing = rep.asic, rep.timing
    qm = asic.blocks["q_memory"]
    model = bits * macro_um2_per_bit(liberty)
    area, cells, ffs = asic.total_um2, asic.total_cells, asic.total_flip_flops
    if macro:
        area, cells, ffs = area - qm.area_um2, cells - qm.cells, ffs - qm.flip_flops
    return SweepLearner(q_memory="macro" if macro else "flip-flops", q_memory_bits=bits, area_um2=area,
                        cells=cells, flip_flops=ffs, fmax_mhz=timing.fmax_mhz, critical_path=timing.critical_path,
                        q_memory_um2=model if macro else qm.area_um2, q_memory_model_um2=model,
                        seconds=rep.seconds.total)


def _fpga_build(image, run, outdir, device):
    """:class:`SweepFpga` of one device; a design that does not fit is reported, not raised."""
    try:
        f = synthesize(build_top(image, run), TOP, outdir, fpga=device, asic=False).fpga[0]
    except UserError as err:
        luts = ffs = 0
        m = re.search(r"has (\d+) LUT4s and (\d+) flip-flops", str(err))
        if m:
            luts, ffs = int(m.group(1)), int(m.group(2))
        return SweepFpga(device, luts, ffs, None, fits=False, note=str(err).splitlines()[0])
    return SweepFpga(device, f.luts_design, f.ffs_design, f.fmax_mhz, f.brams)


def sweep_point(rows, cols, n_actions, outdir, fpga=None, liberty=None, seed=1, learner=False,
                ff_bits=LEARNER_FF_BITS, layout=False, arch="thesis", agents=1, ecc="none",
                layout_max_cells=LAYOUT_MAX_CELLS):
    """Check one configuration under Icarus and synthesise it; return its :class:`SweepRow`
    (and write its ``metrics.json`` beside ``synth/``). ``learner`` also synthesises the on-chip
    learner of that size into ``synth_learn/`` (:func:`sweep_learner`); ``layout`` also places, routes and
    checks the netlist into ``layout/`` (:mod:`qaccel.layout`, no power: the sweep's tables are random) and
    adds the place-and-route figures to ``metrics.json`` (skipped, with the reason in the row's
    ``layout``, for a netlist of more than ``layout_max_cells`` cells); ``ecc`` (a code other than ``"none"``) also
    synthesises the configuration with that memory code into ``synth_ecc_MODE/`` (docs/spec.md section 10)."""
    rng = np.random.default_rng(seed)
    grid = random_map(rows, cols, rng)
    q = rng.normal(size=(grid.n_states, n_actions))
    image = pack(grid, q)
    run = RunConfig.make(20, 100, epsilon=3000, seed=seed, slippery=True, arch=arch, agents=agents)
    check = simulate("iverilog", grid, q, run, image=image, workdir=outdir / "iverilog")
    diff = first_difference(check.records, run_model(grid, q, run))
    design = RunConfig.make(1, 1, arch=arch, agents=agents)
    rep = synthesize(build_top(image, design), TOP, outdir / "synth", liberty=liberty)
    devices = [_fpga_build(image, design, outdir / f"synth_{d}", d) for d in
               ([fpga] if isinstance(fpga, str) else list(fpga or ()))]
    metrics = metrics_from_synth(rep)
    metrics["qaccel__backends__equal_to_model"] = diff is None
    for d in devices:
        if d.fits:
            key = d.device.replace("-", "_")
            metrics.update({f"fpga__{key}__lut__count": d.luts, f"fpga__{key}__ff__count": d.ffs,
                            f"fpga__{key}__bram__count": d.brams, f"fpga__{key}__fmax__mhz": d.fmax_mhz})
    costs = None
    if ecc != "none" and agents == 1:    # the two-agent top has no memory code (docs/spec.md section 10.1)
        costs = inference_costs(image, design, outdir, liberty, ("none", ecc), {"none": rep})
        metrics.update(cost_metrics(costs))
    laid = None
    if layout and layout_max_cells is not None and rep.asic.total_cells > layout_max_cells:
        laid = {"skipped": f"{rep.asic.total_cells:,} cells, above the layout limit of {layout_max_cells:,} "
                           "(place and route would take over an hour; --layout-max-cells raises it)"}
    elif layout:
        res, lm = layout_stage(rep, outdir / "layout", f"qaccel sweep: {rows}x{cols}, {n_actions} actions")
        metrics.update({k: v for k, v in lm.items() if k not in metrics})
        laid = {k: lm.get(k) for k in LAYOUT_FIGURES}
        laid["problems"] = layout_problems(res)
    write_metrics(outdir / "metrics.json", metrics)
    asic, timing = rep.asic, rep.timing
    return SweepRow(rows=rows, cols=cols, states=rows * cols, actions=n_actions,
                    area_um2=asic.total_um2, area_mm2=asic.total_mm2, cells=asic.total_cells,
                    flip_flops=asic.total_flip_flops, transistors=rep.transistors.total,
                    fmax_mhz=timing.fmax_mhz,
                    steps_per_second=None if timing.fmax_mhz is None else timing.fmax_mhz * 1e6,
                    critical_path=timing.critical_path, verilog_equals_model=diff is None, difference=diff,
                    fpga=devices[0] if devices else None,
                    learner=sweep_learner(grid, n_actions, outdir / "synth_learn", liberty, ff_bits) if learner
                    else None, arch=arch, devices=devices, agents=agents, ecc=costs, layout=laid)


def sweep_task(task):
    """:func:`sweep_point` of one ``task``, a tuple ``(name, args, kwargs)``: the configuration's name
    (first, so a failure's message names it however long the rest), its positional and keyword
    arguments; the one-argument, module-level form :func:`~qaccel.runs.executor.run_tasks` calls."""
    _, args, kwargs = task
    return sweep_point(*args, **kwargs)


#: The place-and-route figures a sweep row carries (metrics.json names of ``qaccel layout``).
LAYOUT_FIGURES = ("design__die__area", "design__instance__utilization", "route__wirelength",
                  "magic__drc_error__count", "design__lvs_error__count", "qaccel__route__fmax__mhz")


def layout_table_md(rows):
    """The Markdown table of the rows' layouts (those asked for): figures, or why one was skipped."""
    rows = [r for r in rows if r.layout is not None]
    if not rows:
        return ""
    lines = ["| states | actions | top | cells | die µm² | utilisation | wire mm | DRC | LVS | post-route Fmax MHz |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        top = r.arch + ("" if r.agents == 1 else f" x{r.agents}")
        lay = r.layout
        if "skipped" in lay:
            lines.append(f"| {r.states} | {r.actions} | {top} | {r.cells} | skipped: {lay['skipped']} |" + " |" * 5)
            continue
        lines.append(f"| {r.states} | {r.actions} | {top} | {r.cells} | {lay['design__die__area']:,.0f} | "
                     f"{100 * lay['design__instance__utilization']:.1f}% | {lay['route__wirelength'] / 1000:.2f} | "
                     f"{lay['magic__drc_error__count']} | {lay['design__lvs_error__count']} | "
                     f"{_num(lay['qaccel__route__fmax__mhz'], '.1f')} |")
    return "\n".join(lines)


def _num(x, fmt, scale=1.0):
    return "-" if x is None else format(x / scale, fmt)


def table_md(rows):
    """The sweep's Markdown table of :class:`SweepRow` objects: ASIC figures, then per FPGA device
    LUTs / FFs / block RAMs and Fmax (``n/f``: does not fit the device)."""
    devices = list(dict.fromkeys(d.device for r in rows for d in r.devices))
    head = "".join(f" {d} LUTs/FFs/BRAM | {d} Fmax MHz |" for d in devices)
    lines = [f"| states | grid | actions | top | area mm² | cells | flip-flops | Fmax MHz | M steps/s |{head} "
             "Verilog = model |",
             "|---|---|---|---|---|---|---|---|---|" + "---|---|" * len(devices) + "---|"]
    for r in rows:
        by = {d.device: d for d in r.devices}
        cells = ""
        for name in devices:
            d = by.get(name)
            if d is None:
                cells += " - | - |"
            elif not d.fits:
                cells += f" n/f ({d.luts}/{d.ffs} before P&R) | - |"
            else:
                cells += f" {d.luts}/{d.ffs}/{d.brams} | {_num(d.fmax_mhz, '.1f')} |"
        top = r.arch + ("" if r.agents == 1 else f" x{r.agents}")
        lines.append(f"| {r.states} | {r.rows}x{r.cols} | {r.actions} | {top} | {r.area_mm2:.4f} | {r.cells} | "
                     f"{r.flip_flops} | {_num(r.fmax_mhz, '.1f')} | {_num(r.steps_per_second, '.0f', 1e6)} |"
                     f"{cells} {'yes' if r.verilog_equals_model else 'NO'} |")
    return "\n".join(lines)


def learner_table_md(rows, liberty=None, ff_bits=LEARNER_FF_BITS):
    """The Markdown table of the learners of :class:`SweepRow` objects (those that have one), with the
    Q-memory model stated below it."""
    rows = [r for r in rows if r.learner is not None]
    if not rows:
        return ""
    lines = ["| states | grid | actions | learner cell area mm² | cells | flip-flops | Fmax MHz | Q memory "
             "| Q memory mm² | Q memory model mm² | synthesis s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        x = r.learner
        macro = x.q_memory == "macro"
        mark = "*" if macro else ""
        lines.append(f"| {r.states} | {r.rows}x{r.cols} | {r.actions} | {x.area_um2 / 1e6:.4f}{mark} | {x.cells}{mark} "
                     f"| {x.flip_flops}{mark} | {_num(x.fmax_mhz, '.1f')}{mark} | "
                     f"{'macro (model)' if macro else 'flip-flops (measured)'}, {x.q_memory_bits:,} bits | "
                     f"{x.q_memory_um2 / 1e6:.4f} | {x.q_memory_model_um2 / 1e6:.4f} | {x.seconds:.0f} |")
    per_bit = macro_um2_per_bit(liberty)
    return "\n".join(lines + [
        "",
        f"The learner: W = {LEARNER_Q_BITS}, {LEARNER_COUNTER_BITS}-bit counters. A Q memory of up to "
        f"{ff_bits:,} bits is synthesised as flip-flops and multiplexers and counted in the cell area "
        "(its measured block in the Q memory column). A larger one (*) is not synthesised: the learner is "
        "synthesised around a stand-in with the Q memory's ports, the cell area, cells, flip-flops and Fmax "
        "are those of the logic around the memory (its read and write times are not in that Fmax), and "
        f"the Q memory is a macro of {per_bit:.0f} µm² per bit, reported apart and never added to the cell "
        "area. The model: OSU018 cell areas per bit, one DFFPOSX1 (storage) and three MUX2X1 (two write-port "
        "selects, the library's flip-flop having no enable, and one of the read tree), without address "
        "decoders and buffers; the model column beside the measured blocks shows how close it is. An SRAM "
        "macro would be smaller; this flow has no 180 nm SRAM compiler."])


def plot(rows, path):
    """``sweep.png`` (:func:`qaccel.pictures.sweep_plots.sweep_figure`) and, beside it, ``sweep.plot.json``:
    every point it drew, so what the picture shows can be checked against ``sweep.json``."""
    drawn = sweep_figure(rows, path)
    Path(path).with_suffix(".plot.json").write_text(json.dumps(asdict(drawn), indent=1) + "\n")
    return drawn


def run_sweep(outdir, configs=TABLE_3_1, fpga=("ice40-up5k", "ecp5-25k"), liberty=None, learner=False,
              ff_bits=LEARNER_FF_BITS, layout=False, tops=SWEPT_TOPS, ecc="none", jobs=1,
              layout_max_cells=LAYOUT_MAX_CELLS, allow_drc=False, scheduler=None, learner_sides=LEARNER_SIDES):
    """Run :func:`sweep_point` for each ``(rows, cols, actions)``; write sweep.json/.md/.png; return the
    table's text. ``learner`` adds each configuration's on-chip learner (a second table; minutes per
    configuration) and the pipelined learner of each side of ``learner_sides``
    (:func:`~qaccel.flow.learner_sweep.learner_sweep` into ``outdir/learner_sweep/``, its table in sweep.md;
    about 2.5 minutes for the 7 default sides one after the other); ``layout`` lays out each configuration
    of at most ``layout_max_cells`` cells.
    ``jobs`` 1 with no ``scheduler`` runs the configurations one after the other in this process
    (:func:`~qaccel.runs.executor.run_here`); otherwise they are tasks of
    :func:`~qaccel.runs.executor.run_tasks`: on a local Dask cluster of
    ``jobs`` worker processes (None: one per core), or on the cluster of the ``scheduler`` address
    (``jobs`` then unused). Either way the rows keep the configurations' order and sweep.json is
    rewritten as each row finishes. A layout with DRC errors or an LVS mismatch raises
    :class:`~qaccel.layout.result.LayoutCheckFailed` after the files are written, unless
    ``allow_drc``. Raises :class:`~qaccel.runs.inference.BackendMismatch` after writing them if a
    configuration's Verilog disagreed with the model; a configuration that raised is
    :class:`~qaccel.runs.executor.TaskFailed` naming it, after the others finished."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    points = [(r, c, n, arch, agents) for r, c, n in configs for arch, agents in tops]
    where = outdir.resolve()    # the tasks' folders: absolute, for workers started elsewhere

    def args_of(point):
        r, c, n, arch, agents = point
        name = f"{r}x{c}_{n}" + ("" if arch == "thesis" else f"_{arch}") + ("" if agents == 1 else f"_x{agents}")
        return (name, (r, c, n, where / name, tuple(fpga), liberty),
                dict(learner=learner and arch == "thesis", ff_bits=ff_bits, layout=layout, arch=arch,
                     agents=agents, ecc=ecc, layout_max_cells=layout_max_cells))

    tasks = [args_of(point) for point in points]
    done = [None] * len(points)

    def keep(i, row):    # partial results survive, in the configurations' order
        done[i] = row
        (outdir / "sweep.json").write_text(json.dumps([asdict(x) for x in done if x is not None], indent=1) + "\n")

    if jobs == 1 and scheduler is None:    # no cluster to start for one worker
        run_here(sweep_task, tasks, label="sweep", on_result=keep)
    else:
        run_tasks(sweep_task, tasks, scheduler=scheduler, label="sweep", workers=jobs, on_result=keep)
    rows = done
    md = table_md(rows)
    learners = learner_table_md(rows, liberty, ff_bits)
    if learners:
        md += "\n\nThe on-chip learner of each configuration (OSU018 cells, OpenSTA):\n\n" + learners
    pipelined = ""
    if learner:    # the pipelined learner, 16 to 65,536 states (qaccel.flow.learner_sweep), its own files
        points = learner_sweep(outdir / "learner_sweep", learner_sides, liberty=liberty, jobs=jobs,
                               scheduler=scheduler)
        pipelined = (f"\n## {learner_sweep_title(points)}\n\n"
                     "`learner_sweep/` (learner_sweep.json, learner_sweep.md, metrics.json).\n\n"
                     + learner_sweep_md(points) + "\n")
        md += "\n" + pipelined
    protection = "\n".join(sweep_lines(rows))
    if protection:
        md += "\n\n" + protection
    layouts = layout_table_md(rows)
    if layouts:
        md += "\n\nPlace and route (qaccel layout, no power: the sweep's tables are random):\n\n" + layouts
    (outdir / "sweep.md").write_text("# qaccel sweep: thesis Table 3.1\n\n" + table_md(rows) + "\n\n"
                                     "Area: OSU018 180 nm cell area, memories as flip-flops. Fmax: OpenSTA, typical "
                                     "corner, ideal clock, no wire load. One step per cycle (one agent), so steps/s = "
                                     "Fmax. Two tops (docs/spec.md section 4.2): `thesis` (asynchronous memory reads, "
                                     "one-cycle step) and `pipelined` (block-RAM reads, two stages). FPGA: nextpnr "
                                     "with the clock goal as --freq (iCE40 62.5 MHz, ECP5 150 MHz); n/f: does not "
                                     "fit the device. `x2`: two agents interleaved (section 4.3), each a step every second cycle, "
                                     "together still one step per cycle. "
                                     "Each row's generated Verilog was run under Icarus and compared with the "
                                     "model (last column).\n\n"
                                     "![area, Fmax and throughput against the number of states](sweep.png)\n"
                                     + ("\n## The on-chip learner\n\n" + learners + "\n" if learners else "")
                                     + pipelined
                                     + ("\n" + protection if protection else "")
                                     + ("\n## Place and route\n\nqaccel layout of each configuration (no power: "
                                        "the sweep's tables are random); larger ones are skipped, the row says "
                                        "why.\n\n" + layouts + "\n" if layouts else ""))
    plot(rows, outdir / "sweep.png")
    bad = [r for r in rows if not r.verilog_equals_model]
    if bad:
        raise BackendMismatch(f"sweep {bad[0].rows}x{bad[0].cols}/{bad[0].actions}: iverilog disagrees with the "
                              f"model: {bad[0].difference}; see {outdir / 'sweep.md'}")
    dirty = [r for r in rows if r.layout and r.layout.get("problems")]
    if dirty and not allow_drc:
        r = dirty[0]
        raise LayoutCheckFailed(f"sweep {r.rows}x{r.cols}/{r.actions} {r.arch}: layout " + "; ".join(r.layout["problems"])
                                + f" ({len(dirty)} layouts with findings; see {outdir / 'sweep.md'}; --allow-drc to "
                                "accept)")
    return md + f"\n\nwrote {outdir / 'sweep.json'}, {outdir / 'sweep.md'}, {outdir / 'sweep.png'}"
