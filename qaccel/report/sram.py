"""The section "Memories as SRAM macros (GF180MCU model)" of ``qaccel synth --learn --learner
pipelined`` and of ``qaccel synth --learn --agents 8`` (docs/sram.md): each memory of the design
beside its cells in the netlist and its :mod:`qaccel.synth.sram_macro` model, reported apart from the
cell area, never added to it.

:func:`section` builds the :class:`MacroSection` of a synthesis report and a memory list
(:func:`macro_section`: the pipelined learner's), :func:`markdown` its report lines (worded for the
pipelined learner, or with :data:`EIGHT_WORDING` for the eight-learner top), :func:`metrics` its
``metrics.json`` names.
"""

from dataclasses import dataclass

from qaccel.synth.sram_macro import (CORNER, FF_UM2_PER_BIT, MacroModel, MacroTotals, eight_memories, learner_memories,
                                     macros, source, totals)
from qaccel.tiles import TILE_BITS


@dataclass
class MemoryRow:
    """One memory: its name, block, ``depth`` x ``width``, whether the model makes it a macro, the
    OSU018 cells its block takes in the netlist (um^2, with its submodules; None if the netlist has
    no such block; the whole block's when it holds several memories, as ``qbanks`` the eight Q banks) and
    flip-flops, the flip-flop estimate ``ff_model_um2`` and the macro ``model``."""

    name: str
    block: str
    depth: int
    width: int
    bits: int
    macro: bool
    cells_um2: float | None
    flip_flops: int | None
    ff_model_um2: float
    model: MacroModel


@dataclass
class MacroSection:
    """The memories (:class:`MemoryRow`) and their macros' :class:`~qaccel.synth.sram_macro.MacroTotals`;
    the netlist's cell area ``cell_um2`` split into ``logic_um2`` (without the memory blocks) and
    ``memory_cells_um2`` (the memory blocks), of which ``kept_cells_um2`` stay flip-flops under the
    model; the cells' OpenSTA Fmax; ``read_fits``: whether the macros' clock-to-Q plus the whole
    OSU018 critical path fits in the design cycle the macros allow (None without a macro)."""

    corner: str
    source: str
    ff_um2_per_bit: float
    memories: list
    totals: MacroTotals
    cell_um2: float
    memory_cells_um2: float
    kept_cells_um2: float
    logic_um2: float
    cell_fmax_mhz: float | None
    read_fits: bool | None


def _block_cells(asic, block):
    b = asic.blocks.get(block)
    return (None, None) if b is None else (b.area_incl_submodules_um2 * b.instances, b.flip_flops * b.instances)


def macro_section(syn, rows, cols, n_actions, q_bits, tile_bits=TILE_BITS):
    """The :class:`MacroSection` of the pipelined learner's :class:`~qaccel.synth.SynthReport`
    ``syn``, synthesised for a ``rows`` x ``cols`` grid, ``n_actions`` actions, W = ``q_bits`` and
    ``tile_bits``-bit environment words (:func:`~qaccel.synth.sram_macro.learner_memories`)."""
    return section(syn, learner_memories(rows, cols, n_actions, q_bits, tile_bits))


def eight_section(syn, rows, cols, n_actions, q_bits, tile_bits=TILE_BITS):
    """The :class:`MacroSection` of the eight-learner top's SynthReport ``syn`` (parameters as
    :func:`macro_section`; the memories :func:`~qaccel.synth.sram_macro.eight_memories`)."""
    return section(syn, eight_memories(rows, cols, n_actions, q_bits, tile_bits))


def section(syn, mems):
    """The :class:`MacroSection` of the :class:`~qaccel.synth.SynthReport` ``syn`` and its memories
    ``mems`` (:class:`~qaccel.synth.sram_macro.MemoryMacro` objects): a block that holds several
    memories counts once in the memory blocks' cells, and stays flip-flops when none of them is a macro."""
    out = []
    for x in mems:
        cells, ffs = _block_cells(syn.asic, x.block)
        out.append(MemoryRow(name=x.name, block=x.block, depth=x.depth, width=x.width, bits=x.bits, macro=x.macro,
                             cells_um2=cells, flip_flops=ffs, ff_model_um2=x.ff_model_um2, model=x.model))
    tot = totals(mems)
    blocks = {}                      # block -> (its cells, whether one of its memories is a macro)
    for r in out:
        if r.cells_um2 is not None:
            blocks[r.block] = r.cells_um2, blocks.get(r.block, (0.0, False))[1] or r.macro
    memory_cells = sum((cells for cells, _ in blocks.values()), 0.0)
    kept = sum((cells for cells, macro in blocks.values() if not macro), 0.0)
    fmax = syn.timing.fmax_mhz if syn.timing is not None else None
    fits = None
    if tot.count and fmax:
        fits = tot.read_ns + 1000.0 / fmax <= 1000.0 / tot.fmax_mhz
    cell = syn.asic.total_um2
    return MacroSection(corner=CORNER, source=source(), ff_um2_per_bit=FF_UM2_PER_BIT, memories=out, totals=tot,
                        cell_um2=cell, memory_cells_um2=memory_cells, kept_cells_um2=kept,
                        logic_um2=cell - memory_cells, cell_fmax_mhz=fmax, read_fits=fits)


def _um2(x):
    return "-" if x is None else f"{x:,.0f}"


@dataclass(frozen=True)
class Wording:
    """The design's sentences in :func:`markdown`: ``design`` (whose memories), ``ports`` (which
    memories are 1R1W and 1RW, and the clock that gives), ``blocks`` (what the memory blocks hold
    beside the memories)."""

    design: str
    ports: str
    blocks: str


#: The pipelined learner's wording (:func:`markdown`'s default).
LEARNER_WORDING = Wording(
    design="the learner",
    ports="The Q table reads a row and writes an entry every cycle (1R1W): the model clocks its macros at twice the "
          "learner's clock, the read in the first half and the write in the second, so the learner's clock is at "
          "most 1 / (2 Tcyc); the environment is only read while the learner runs (1RW: 1 / Tcyc).",
    blocks="The Q table's block also holds its read register (a macro's own output register) and the forward "
           "register of the last write with its multiplexers (which a macro design keeps), so the logic is a slight "
           "underestimate.")

#: The eight-learner top's wording (docs/spec.md 9.7, :func:`~qaccel.synth.sram_macro.eight_memories`).
EIGHT_WORDING = Wording(
    design="the eight-learner top",
    ports="Each of the eight Q banks, one per learner, is read at most once and written at most once a cycle "
          "(1R1W): the model clocks its macros at twice the top's clock, the read in the first half and the write "
          "in the second, so the top's clock is at most 1 / (2 Tcyc); the environment (with walls also its copy "
          "`env_here`) is only read while the top runs (1RW: 1 / Tcyc).",
    blocks="The eight banks are one block, `qbanks`, which also holds each bank's read register (a macro's own "
           "output register), the two read ports' bank-select registers and their 8:1 read multiplexers (which a "
           "macro design keeps), so the logic is an underestimate.")


def _cells(rows):
    """The "cells now" column of each of ``rows``: a block of several memories is given once, at its first."""
    first, count = {}, {}
    for r in rows:
        first.setdefault(r.block, r.name)
        count[r.block] = count.get(r.block, 0) + 1
    out = []
    for r in rows:
        if r.cells_um2 is None:
            out.append("not in the netlist")
        elif count[r.block] == 1:
            out.append(f"{r.cells_um2:,.0f} ({r.flip_flops:,} FFs)")
        elif first[r.block] == r.name:
            out.append(f"{r.cells_um2:,.0f} ({r.flip_flops:,} FFs): the block's, its {count[r.block]} memories")
        else:
            out.append(f"in `{r.block}` with {first[r.block]}")
    return out


def markdown(sec, wording=LEARNER_WORDING):
    """The report lines of a :class:`MacroSection`, with the design's sentences ``wording`` (a
    :class:`Wording`: :data:`LEARNER_WORDING` or :data:`EIGHT_WORDING`)."""
    t = sec.totals
    out = ["## Memories as SRAM macros (GF180MCU model)", "",
           "Reported apart from the cell area above, never added to it (docs/sram.md). "
           f"Each memory of {wording.design} is "
           f"modelled as single-port (1RW) SRAM macros: {sec.source}; at the 1.8 V typical corner "
           f"(`{sec.corner}`: OSU018's voltage and corner, like for like), tiled by one macro type in 8-bit slices "
           f"and banks, the tiling of least area. {wording.ports} A memory is a macro when its macros' area "
           f"is below {sec.ff_um2_per_bit:.0f} µm² a bit (a flip-flop memory's OSU018 cells: DFFPOSX1 and three "
           "MUX2X1); the others stay flip-flops. Not modelled: wiring, bank multiplexers and decoding, the "
           "double pumping's extra registers and multiplexers.", "",
           "| memory | block | words x bits | bits | cells now (µm², flip-flops) | macro | macro model | "
           "macro area (µm²) | clock limit (MHz) | clock to Q (ns) | read / write a word (pJ) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r, cells in zip(sec.memories, _cells(sec.memories)):
        m = r.model
        verdict = "yes" if r.macro else f"no: flip-flops ({r.ff_model_um2:,.0f} µm² at {sec.ff_um2_per_bit:.0f}/bit)"
        out.append(f"| {r.name} | `{r.block}` | {r.depth:,} x {r.width} | {r.bits:,} | {cells} | {verdict} | "
                   f"{m.count} x `{m.macro}` ({m.slices} x {m.banks}: slices x banks) | {m.area_um2:,.0f} | "
                   f"{m.fmax_mhz:.1f} | {m.read_ns:.2f} | {m.read_pj:,.1f} / {m.write_pj:,.1f} |")
    blocks = ", ".join(f"`{b}`" for b in dict.fromkeys(r.block for r in sec.memories))
    out += ["", f"- Cell area {sec.cell_um2:,.0f} µm² = logic without memories **{sec.logic_um2:,.0f} µm²** + the "
            f"memory blocks ({blocks}) {sec.memory_cells_um2:,.0f} µm² as flip-flops. {wording.blocks}"]
    if t.count:
        out.append(f"- With the model's macros: cells {sec.logic_um2 + sec.kept_cells_um2:,.0f} µm² (the logic and "
                   f"the memories that stay flip-flops) and, apart, **{t.count} macros of {t.area_um2:,.0f} µm²** "
                   f"({t.area_um2 / 1e6:.3f} mm²).")
        crit = "" if sec.cell_fmax_mhz is None else (
            f" The read's clock-to-Q {t.read_ns:.2f} ns plus the whole OSU018 critical path "
            f"({1000.0 / sec.cell_fmax_mhz:.2f} ns, an upper bound of the logic after the read) "
            f"{'fits in' if sec.read_fits else 'exceeds'} that cycle ({1000.0 / t.fmax_mhz:.2f} ns).")
        out.append(f"- Clock: the cells' OpenSTA Fmax is {_fmt_mhz(sec.cell_fmax_mhz)}; the macros allow at most "
                   f"**{t.fmax_mhz:.1f} MHz**.{crit} One read and one write of every macro memory's word take "
                   f"{t.read_pj:,.1f} pJ and {t.write_pj:,.1f} pJ (an entry write enables only its entry's slices).")
    else:
        out.append("- No memory of this size is a macro under the rule: the design is the cells above; the macro "
                   "columns show what macros would cost.")
    return out + [""]


def _fmt_mhz(x):
    return "not measured" if x is None else f"{x:.1f} MHz"


def metrics(sec, prefix="qaccel__plearn__"):
    """The ``metrics.json`` figures of a :class:`MacroSection` (docs/metrics.md), named ``prefix`` +
    ``macro__area`` etc. (the pipelined learner's ``qaccel__plearn__``, the eight top's ``qaccel__eight__``)."""
    t = sec.totals
    figures = {"macro__area": t.area_um2, "macro__count": t.count, "macro__fmax__mhz": t.fmax_mhz,
               "macro__read__ns": t.read_ns, "macro__read__pj": t.read_pj, "macro__write__pj": t.write_pj,
               "memory__area": sec.memory_cells_um2, "ff_memory__area": sec.kept_cells_um2,
               "logic__area": sec.logic_um2}
    return {prefix + name: value for name, value in figures.items()}


#: The sizes of docs/sram.md's table: thesis Table 3.1 (4x4 .. 32x32, 4 and 8 actions), then up to
#: 256 x 256 (65,536 states); (rows, cols, actions).
DOC_SIZES = ([(side, side, n) for side in (4, 8, 16, 32) for n in (4, 8)]
             + [(side, side, n) for side in (64, 128, 256) for n in (4, 8)])


def size_table(sizes=DOC_SIZES, q_bits=16):
    """Markdown lines of docs/sram.md's table: for each ``(rows, cols, actions)`` of ``sizes`` and W =
    ``q_bits``, the pipelined learner's memories (:func:`~qaccel.synth.sram_macro.learner_memories`,
    2-bit environment words) as macros or flip-flops, and the macros' total area, count and clock."""
    out = ["| grid | actions | Q table (words x bits) | Q table | environment | macros | macro area (mm²) | "
           "clock limit (MHz) |", "|---|---|---|---|---|---|---|---|"]
    for rows, cols, n in sizes:
        q, env = learner_memories(rows, cols, n, q_bits)
        out.append(f"| {rows}x{cols} | {n} | {q.depth:,} x {q.width} ({q.bits:,} bits) | {_cell(q)} | {_cell(env)} | "
                   + _totals_cells([q, env]))
    return out


def _cell(x, copies=1):
    """A table cell: ``copies`` of the memory ``x`` as macros, or as flip-flops at the per-bit figure."""
    m, n = x.model, copies
    if x.macro:
        return f"{n * m.count:,} x {m.macro_words}x{m.macro_bits} ({n * m.area_um2 / 1e6:,.3f} mm²)"
    return f"flip-flops ({n * x.ff_model_um2 / 1e6:,.3f} mm² at {FF_UM2_PER_BIT:.0f}/bit)"


def _totals_cells(mems):
    """The last three cells of a size table's row: the macros of ``mems``, their area (mm²) and clock."""
    t = totals(mems)
    area, clock = ("-", "-") if not t.count else (f"{t.area_um2 / 1e6:,.3f}", f"{t.fmax_mhz:.1f}")
    return f"{t.count:,} | {area} | {clock} |"


#: The sizes of docs/sram.md's eight-learner table: thesis Table 3.1 (the top's grids are at most 32 x 32).
EIGHT_DOC_SIZES = [(side, side, n) for side in (4, 8, 16, 32) for n in (4, 8)]


def eight_size_table(sizes=EIGHT_DOC_SIZES, q_bits=16):
    """Markdown lines of docs/sram.md's eight-learner table: for each ``(rows, cols, actions)`` of
    ``sizes`` and W = ``q_bits``, the eight-learner top's memories
    (:func:`~qaccel.synth.sram_macro.eight_memories`, no walls) as macros or flip-flops, and the macros'
    total area, count and clock."""
    out = ["| grid | actions | a Q bank (words x bits) | the 8 Q banks | environment | macros | macro area (mm²) | "
           "clock limit (MHz) |", "|---|---|---|---|---|---|---|---|"]
    for rows, cols, n in sizes:
        mems = eight_memories(rows, cols, n, q_bits)
        q, env = mems[0], mems[-1]
        banks = sum(x.block == q.block for x in mems)
        out.append(f"| {rows}x{cols} | {n} | {q.depth:,} x {q.width} ({q.bits:,} bits) | {_cell(q, banks)} | "
                   f"{_cell(env)} | " + _totals_cells(mems))
    return out


def macro_table(corner=CORNER):
    """Markdown lines of docs/sram.md's table of the four macros at ``corner``: size, area, area a bit,
    minimum clock period, the 1R1W clock limit 1 / (2 Tcyc), clock to Q and energy per access."""
    out = ["| macro | words x bits | width x height (µm) | area (µm²) | µm² a bit | Tcyc (ns) | 1R1W clock (MHz) | "
           "clock to Q (ns) | read / write (pJ) |", "|---|---|---|---|---|---|---|---|---|"]
    for m in macros(corner):
        out.append(f"| `{m.name}` | {m.words} x {m.bits} | {m.width_um} x {m.height_um} | {m.area_um2:,.0f} | "
                   f"{m.area_um2 / (m.words * m.bits):.1f} | {m.tcyc_ns} | {1000 / (2 * m.tcyc_ns):.1f} | "
                   f"{m.clock_to_q_ns} | {m.read_pj} / {m.write_pj} |")
    return out
