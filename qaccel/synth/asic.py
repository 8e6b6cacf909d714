"""Generic synthesis, the CMOS transistor estimate and the OSU018 standard-cell mapping.

One Yosys run (:func:`asic_script`) produces three views of the design, all
with the hierarchy kept, so that every block is counted on its own (see
:mod:`qaccel.synth.yosys` for block paths and counting):

generic (:class:`GenericReport`)
    ``synth -top NAME -noabc``, flip-flops with enable or synchronous reset
    lowered to plain ``$_DFF_P_`` plus gates (``dfflegalize``, as the OSU018
    library, DFFPOSX1 with no enable and no reset, needs anyway; this also keeps
    Yosys 0.70's ABC from running once per enable signal, i.e. once per memory
    word), ``abc``: cells by type of Yosys's generic gate library.
transistors (:class:`TransistorReport`)
    Yosys's CMOS cost model (``stat -tech cmos``; :data:`CMOS_TRANSISTORS`)
    applied per block to the generic netlist.
asic (:class:`AsicReport`)
    The same netlist mapped to the OSU 0.18 um standard cells (the thesis chip
    is 180 nm): ``dfflibmap -liberty L; abc -liberty L -script S; stat -liberty L``.
    ``S`` (:data:`DEFAULT_ABC_SCRIPT`) buffers and sizes: plain ``abc -liberty``
    inserts no fanout buffers, and STA then reports an unbuffered high-fanout net
    as the "critical path". Areas are the liberty ``area`` values (µm² for
    OSU018). Memories (``amaranth.lib.memory``, async read) become flip-flops
    plus read multiplexers by Yosys ``memory_map`` (inside ``synth``): there is
    no SRAM macro in this flow, so a memory costs about one DFFPOSX1 (96 µm²)
    per bit plus its multiplexer tree. Writes ``asic_hier.v`` (hierarchical) and
    ``asic_flat_unbuffered.json`` (flattened, for :mod:`qaccel.synth.fanout`).
"""

import os
import re
from dataclasses import dataclass, field

from ..errors import UserError
from ..tools import require
from .fanout import FanoutBuffers
from .yosys import (TOP_BLOCK, block_path, hier_sum, instance_counts, is_generic_ff, load_json,
                    modules, split_types)

#: ABC script for the standard-cell mapping: structural hashing, FRAIG, choice
#: computation, delay-oriented mapping, then fanout buffering (at most 8 loads
#: per net) and gate up/down-sizing.
DEFAULT_ABC_SCRIPT = "+strash;ifraig;dch,-f;map,-B,0.9;topo;buffer,-N,8;upsize;dnsize"

#: Transistors per Yosys generic gate: Yosys's CMOS cost model (kernel/cost.h, ``stat -tech cmos``).
CMOS_TRANSISTORS = {
    "$_BUF_": 1, "$_NOT_": 2, "$_AND_": 6, "$_NAND_": 4, "$_OR_": 6, "$_NOR_": 4,
    "$_ANDNOT_": 6, "$_ORNOT_": 6, "$_XOR_": 12, "$_XNOR_": 12, "$_AOI3_": 6, "$_OAI3_": 6,
    "$_AOI4_": 8, "$_OAI4_": 8, "$_MUX_": 12, "$_NMUX_": 10, "$_DFF_P_": 16, "$_DFF_N_": 16,
}

_DFF_LEGAL = ("-cell $_DFF_?_ 01 -cell $_DFF_???_ 01 -cell $_DFFSR_???_ 01 "
              "-cell $_DLATCH_?_ 01 -cell $_DLATCH_???_ 01 -cell $_SR_??_ x")


def check_abc_script(abc_script):
    """Refuse an ABC script that is not one word (Yosys ``-script`` syntax)."""
    if not isinstance(abc_script, str) or not abc_script or any(c.isspace() for c in abc_script):
        raise UserError(f"abc_script must be one word (Yosys -script syntax: '+cmd,arg;cmd2'), "
                        f"not {abc_script!r}")


#: A light ABC script for the generic (statistics) mapping: Yosys's default ``abc``
#: runs for over 20 minutes on the learner's run-time multipliers in WebAssembly;
#: this maps them in seconds (cell counts within a few percent).
FAST_GENERIC_ABC_SCRIPT = "+strash;dretime;map"


#: Before ``synth``, for a design whose memories carry a code (docs/spec.md section 10): map the
#: memories to flip-flops and keep every one of them. Some stored bits of a coded word equal
#: others (SECDED of a 2-bit tile code stores two check bits that copy the data bits), and Yosys
#: would merge those flip-flops into one, a single physical bit whose upset then flips two bits
#: of the word; a coded memory keeps every stored bit, as the code (and the fault campaign)
#: assume. Nothing else is kept.
KEEP_MEMORY_BITS = """\
proc
opt -nodffe -nosdff
memory -nomap
memory_map
setattr -set keep 1 c:$memory*
"""


def asic_script(name, liberty, abc_script, generic_abc_script=None, keep_memory_bits=False, booth=False):
    """The Yosys script for ``design.il``: statistics of the three views, the netlists.
    ``generic_abc_script`` replaces Yosys's default script of the generic ``abc`` step;
    ``keep_memory_bits`` maps the memories first and keeps their flip-flops (:data:`KEEP_MEMORY_BITS`);
    ``booth`` maps the multipliers as Booth multipliers with an adder tree (``synth -booth``)."""
    lib = os.path.basename(liberty)
    generic_abc = "abc" if generic_abc_script is None else f"abc -script {generic_abc_script}"
    keep = KEEP_MEMORY_BITS if keep_memory_bits else ""
    return f"""\
# qaccel synthesis: generic statistics, CMOS transistor estimate, OSU018 mapping
read_rtlil design.il
hierarchy -check -top {name}
tee -q -o stat_rtl.json stat -json
{keep}# synth without its ABC step: Yosys 0.70's abc runs once per (clock, enable)
# domain, i.e. once per memory word after memory_map (minutes in WebAssembly).
# Lowering the flip-flops to plain D flip-flops first leaves one domain.
synth -top {name} -noabc{" -booth" if booth else ""}
dfflegalize {_DFF_LEGAL}
{generic_abc}
opt -fast
tee -q -o stat_generic.json stat -json
tee -q -o stat_cmos.json stat -tech cmos -json
rename -wire -suffix _reg t:$_*DFF*_ t:$_DLATCH*_ t:$_SR_*_
dfflibmap -liberty {lib}
abc -liberty {lib} -script {abc_script}
opt_clean
tee -q -o stat_asic.json stat -liberty {lib} -json
tee -q -o stat_asic.txt stat -liberty {lib}
write_verilog -noattr -noexpr asic_hier.v
flatten
opt_clean
write_json asic_flat_unbuffered.json
"""


# ---------------------------------------------------------------- design information

@dataclass
class MemoryInfo:
    """The memories of one block before mapping: how many, and their bits."""

    block: str
    module: str
    memories: int
    bits: int


def memories(rtl_stat, top):
    """The :class:`MemoryInfo` of every block with a memory, from ``stat_rtl.json``."""
    return [MemoryInfo(block_path(mod, top), mod, v["num_memories"], v.get("num_memory_bits", 0))
            for mod, v in modules(rtl_stat).items() if v.get("num_memories")]


# ---------------------------------------------------------------- generic

@dataclass
class GenericBlock:
    """One block of the generic netlist: its own cells (submodules not included)."""

    module: str
    instances: int
    cells: int
    flip_flops: int
    by_type: dict
    submodules: dict  # block path -> instances


@dataclass
class GenericReport:
    command: str
    blocks: dict  # block path -> GenericBlock
    total_cells: int
    total_flip_flops: int


def generic_report(stat, top, generic_abc_script=None):
    """The :class:`GenericReport` from ``stat_generic.json``."""
    mods = modules(stat)
    names = set(mods)
    inst = instance_counts(mods, top)
    blocks = {}
    for mod, v in mods.items():
        cells, subs = split_types(v.get("num_cells_by_type", {}), names)
        blocks[block_path(mod, top)] = GenericBlock(
            module=mod, instances=inst[mod], cells=sum(cells.values()),
            flip_flops=sum(n for t, n in cells.items() if is_generic_ff(t)),
            by_type=dict(sorted(cells.items())),
            submodules={block_path(s, top): n for s, n in subs.items()})
    return GenericReport(
        command=f"synth -top {top} -noabc; dfflegalize (plain D flip-flops); "
                f"{'abc' if generic_abc_script is None else 'abc -script ' + generic_abc_script}; "
                "opt -fast (hierarchy kept)",
        blocks=blocks,
        total_cells=sum(b.cells * b.instances for b in blocks.values()),
        total_flip_flops=sum(b.flip_flops * b.instances for b in blocks.values()))


# ---------------------------------------------------------------- transistors

@dataclass
class TransistorBlock:
    module: str
    instances: int
    transistors: int
    transistors_incl_submodules: int


@dataclass
class TransistorReport:
    """Transistors per block; ``yosys_total`` is Yosys's own (hierarchical) figure for the top,
    which should equal ``total``; ``exact`` is false when a cell type has no cost."""

    method: str
    blocks: dict  # block path -> TransistorBlock
    total: int
    exact: bool
    cells_without_cost: list
    yosys_total: str | None

    @property
    def yosys_count(self):
        """Yosys's figure as a number: newer Yosys builds print a lower bound as ``994+``."""
        return None if self.yosys_total is None else int(self.yosys_total.rstrip("+"))


def transistor_report(generic, cmos, top):
    """Per-block transistor counts from the generic netlist's cell types and :data:`CMOS_TRANSISTORS`.

    Computed here per block, because Yosys's per-module figure includes the
    submodules a module instantiates.
    """
    own, unknown = {}, set()
    for path, b in generic.blocks.items():
        n = 0
        for t, k in b.by_type.items():
            if t in CMOS_TRANSISTORS:
                n += k * CMOS_TRANSISTORS[t]
            else:
                unknown.add(t)
        own[path] = n

    def incl(path):
        return own[path] + sum(k * incl(sub) for sub, k in generic.blocks[path].submodules.items())

    blocks = {path: TransistorBlock(b.module, b.instances, own[path], incl(path))
              for path, b in generic.blocks.items()}
    yosys_top = modules(cmos).get(top, {}).get("estimated_num_transistors")
    return TransistorReport(
        method="Yosys CMOS cost per generic gate (stat -tech cmos: NAND2 4, MUX2 12, D flip-flop 16, ...) "
               "on the generic netlist, flip-flops lowered to plain D flip-flops plus gates",
        blocks=blocks,
        total=sum(b.transistors * b.instances for b in blocks.values()),
        exact=not unknown,
        cells_without_cost=sorted(unknown),
        yosys_total=None if yosys_top is None else str(yosys_top))


# ---------------------------------------------------------------- standard cells

@dataclass
class BlockArea:
    """One block of the OSU018 netlist: its own cells and area (submodules not included),
    and ``area_incl_submodules_um2`` with them."""

    module: str
    instances: int
    area_um2: float
    sequential_area_um2: float
    cells: int
    flip_flops: int
    by_type: dict
    submodules: dict  # block path -> instances
    area_incl_submodules_um2: float
    cells_not_in_liberty: list = field(default_factory=list)


@dataclass
class AsicReport:
    """The standard-cell mapping: blocks, totals (of the hierarchical netlist, without the
    fanout buffers), the netlist files (relative to the synthesis folder)."""

    library: str
    liberty: str
    cell_models: str | None
    mapping: str
    abc_script: str
    memories: str
    area_unit: str
    counting: str
    blocks: dict  # block path -> BlockArea
    total_um2: float
    total_mm2: float
    yosys_design_total_um2: float
    flat_total_um2: float
    total_cells: int
    total_flip_flops: int
    sequential_um2: float
    netlist_hier: str
    netlist_flat: str
    flat_note: str
    fanout_buffers: FanoutBuffers
    yosys_warnings: list


def _parse_area_text(text):
    """{module: (own area, own sequential area)} from ``stat -liberty`` text output."""
    out = {}
    for m in re.finditer(r"Chip area for module '\\?([^']+)':\s*([0-9.eE+-]+)\s*\n"
                         r"(?:\s*of which used for sequential elements:\s*([0-9.eE+-]+))?", text):
        out[m.group(1)] = (float(m.group(2)), float(m.group(3) or 0.0))
    return out


def _cell_models_path():
    try:
        return require("osu018-verilog")
    except UserError:
        return None


def block_areas(stat, text_area, lib_cells, top):
    """``{block path: BlockArea}`` from ``stat_asic.json`` and the areas of ``stat_asic.txt``."""
    mods = modules(stat)
    names = set(mods)
    inst = instance_counts(mods, top)
    own, rows = {}, {}
    for mod, v in mods.items():
        cells, subs = split_types(v.get("num_cells_by_type", {}), names)
        computed = sum(n * lib_cells[t].area for t, n in cells.items() if t in lib_cells)
        area, seq = text_area.get(mod, (computed, None))
        if seq is None:
            seq = sum(n * lib_cells[t].area for t, n in cells.items() if t in lib_cells and lib_cells[t].sequential)
        own[mod] = area
        rows[mod] = (cells, subs, area, seq)
    incl = hier_sum(mods, own)
    blocks = {}
    for mod, (cells, subs, area, seq) in rows.items():
        blocks[block_path(mod, top)] = BlockArea(
            module=mod, instances=inst[mod], area_um2=round(area, 3), sequential_area_um2=round(seq, 3),
            cells=sum(cells.values()),
            flip_flops=sum(n for t, n in cells.items() if t in lib_cells and lib_cells[t].sequential),
            by_type=dict(sorted(cells.items())),
            submodules={block_path(s, top): n for s, n in subs.items()},
            area_incl_submodules_um2=round(incl[mod], 3),
            cells_not_in_liberty=sorted(t for t in cells if t not in lib_cells))
    return blocks


def asic_report(outdir, top, liberty, abc_script, lib_cells, fanout_buffers, warnings):
    """The :class:`AsicReport` from the statistics files the two Yosys runs left in ``outdir``."""
    stat = load_json(os.path.join(outdir, "stat_asic.json"))
    flat = load_json(os.path.join(outdir, "stat_asic_flat.json"))
    with open(os.path.join(outdir, "stat_asic.txt")) as f:
        text_area = _parse_area_text(f.read())
    blocks = block_areas(stat, text_area, lib_cells, top)
    total = sum(b.area_um2 * b.instances for b in blocks.values())
    flat_area = float(modules(flat).get(top, {}).get("area", total))
    design_area = float(stat.get("design", {}).get("area", total))
    return AsicReport(
        library="OSU018 (Oklahoma State University 0.18 um standard cells)",
        liberty=liberty,
        cell_models=_cell_models_path(),
        mapping="dfflibmap -liberty L; abc -liberty L -script S; no flattening",
        abc_script=abc_script,
        memories="mapped to flip-flops and read multiplexers by Yosys memory_map (inside synth); no SRAM macro",
        area_unit="um2 (liberty area units of OSU018)",
        counting=f"area_um2 is a block's own cells; a parent's excludes the submodules it instantiates "
                 f"({TOP_BLOCK} = the glue logic and memories written in the top itself); "
                 "area_incl_submodules_um2 adds them; total_um2 = sum of area_um2 x instances",
        blocks=blocks,
        total_um2=round(total, 3),
        total_mm2=round(total / 1e6, 6),
        yosys_design_total_um2=round(design_area, 3),
        flat_total_um2=round(flat_area, 3),
        total_cells=sum(b.cells * b.instances for b in blocks.values()),
        total_flip_flops=sum(b.flip_flops * b.instances for b in blocks.values()),
        sequential_um2=round(sum(b.sequential_area_um2 * b.instances for b in blocks.values()), 3),
        netlist_hier="asic_hier.v",
        netlist_flat="asic_flat.v",
        flat_note="asic_flat.v (STA, gate-level simulation) is asic_hier.v flattened plus fanout buffer trees",
        fanout_buffers=fanout_buffers,
        yosys_warnings=warnings)
