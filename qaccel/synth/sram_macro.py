"""ASIC memories as SRAM macros: a sourced area, timing and energy model (docs/sram.md).

The OSU018 flow (:mod:`qaccel.synth.asic`) maps every memory to flip-flops and multiplexers. This
module models a memory instead as published 180 nm SRAM macros: the four GlobalFoundries GF180MCU
synchronous single-port (1RW) macros, 64, 128, 256 and 512 words of 8 bits, whose datasheet
figures are copied into :data:`DATA_FILE` with the repository, commit and file of each number.
The model is reported apart from the cell area and never added to it.

The model
---------
:func:`tile` builds a memory of ``depth`` words of ``width`` bits from one macro type: ``width``
in 8-bit slices (each macro has a bit write mask, so a narrower write enables only its slices)
times ``depth`` in banks of the macro's words, choosing the macro type of least total area. Its
figures are the datasheet's at :data:`CORNER`, the 1.8 V typical corner: OSU018 is characterised
at 1.8 V typical, so this is the like-for-like comparison (the 3.3 V and 5.0 V corners are in the
data for reference; the macros' periphery is 5 V transistors, and at 5.0 V their cycle is about a
quarter of the 1.8 V one).

The learner's Q table reads a row and writes an entry every cycle (1R1W); the macros are 1RW (as
is the environment's use: read every cycle, written by the host only while the learner is idle).
A 1R1W memory is modelled as the macros clocked at twice the design's clock (double pumped): the
read at the design's clock edge, the write half a cycle later. So the design's clock is at most
1 / (2 Tcyc) (:data:`PORTS`: accesses per design cycle). The macros' Q holds the read data
through the write and until the next read (truth table), so the read's clock-to-Q plus the logic
after it must fit in the design's whole cycle, 2 Tcyc: :attr:`MacroModel.read_ns` reports it.
Not modelled: wiring, the bank output multiplexer and bank decoding, and the extra multiplexers
and registers of double pumping (the write data and address held for the second half).

Energy: the datasheet gives power in uW with one access a cycle at 1 MHz, i.e. pJ per access
(all data inputs switching for a write; all address inputs and outputs for a read). A read or
write of the whole word enables one bank's slices; standby power (at most 0.00008 uW) is left out.

Which memories are macros
-------------------------
:func:`is_macro`: a memory is a macro when its tiling's area is below :data:`FF_UM2_PER_BIT` per
bit, the flip-flop memory's area per bit in OSU018 cells. A macro's area does not shrink with its
use: the smallest (64 x 8, 100,572 um^2, 196 um^2 a bit when full) costs more than flip-flops for
a memory of fewer than 420 bits, and eight of them for thesis4x4's 16-word, 64-bit Q table
(804,572 um^2) three times its flip-flops. The per-bit figure is a lower bound of a flip-flop
memory's cost (decoders and buffers left out), so a memory is a macro only where it clearly wins.
"""

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from gateware.learn.eight import AGENTS
from qaccel.memmap import MemMap
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS

#: The published figures (docs/sram.md): the macros' dimensions, AC characteristics and power at
#: every corner of their datasheets, each section with the file it was copied from.
DATA_FILE = Path(__file__).resolve().parent / "data" / "gf180mcu_sram.json"

#: The corner of the model: typical process, 1.8 V, 25 C (the voltage and corner OSU018 is at).
CORNER = "tt_025C_1v80"

#: Accesses per design cycle a memory's ports need, by port set: a 1RW macro serves one.
PORTS = {"1RW": 1, "1R1W": 2}

#: The flip-flop memory's OSU018 cell area per bit (um^2): one DFFPOSX1 (96) and three MUX2X1 (48
#: each: the write-enable and write-select multiplexers the enable-less flip-flop needs, and the
#: read tree's); the same figure as :func:`qaccel.flow.sweep.macro_um2_per_bit` (the measured Q
#: memory blocks: 243 um^2 a bit for the pipelined learner on thesis4x4, 259-278 for the classic).
FF_UM2_PER_BIT = 240.0


@dataclass(frozen=True)
class Macro:
    """One macro at one corner: ``words`` x ``bits``, its area (um^2), minimum clock period
    ``tcyc_ns``, clock-to-Q ``clock_to_q_ns`` (the later of Q high and Q low), energy per read
    and per write of its word (pJ), standby power (uW) and the files they come from."""

    name: str
    words: int
    bits: int
    width_um: float
    height_um: float
    area_um2: float
    tcyc_ns: float
    clock_to_q_ns: float
    read_pj: float
    write_pj: float
    standby_uw: float
    corner: str
    files: tuple


@lru_cache(maxsize=None)
def _data():
    return json.loads(DATA_FILE.read_text())


def source():
    """The model's source, as one line: repository, commit and the files read at :data:`CORNER`."""
    s = _data()["source"]
    return (f"the GlobalFoundries GF180MCU 180 nm SRAM macros, {s['repository']} at commit {s['commit']}, "
            "cells/<macro>/specs/6_Physical_Dimensions.csv, 5_AC_Characteristics3.csv and "
            "4_Power_Consumption3.csv (1.8 V)")


def _section(by_volt, corner, what, name):
    for volt in by_volt.values():
        if corner in volt["corners"]:
            return volt["file"], volt["corners"][corner]
    raise ValueError(f"SRAM macro {name}: no {what} figures at corner {corner!r}")


@lru_cache(maxsize=None)
def macros(corner=CORNER):
    """The four macros at ``corner`` (a key such as ``"tt_025C_1v80"``, ``"ss_125C_3v00"``), fewest
    words first. Raises ValueError for a corner the data does not have."""
    out = []
    for name, m in _data()["macros"].items():
        ac_file, ac = _section(m["ac"], corner, "AC", name)
        pw_file, pw = _section(m["power"], corner, "power", name)
        dim = m["dimensions"]
        # uW at 1 MHz with one access a cycle = pJ per access
        out.append(Macro(name=name, words=m["words"], bits=m["bits"], width_um=dim["width_um"],
                         height_um=dim["height_um"], area_um2=dim["area_um2"], tcyc_ns=ac["Tcyc"],
                         clock_to_q_ns=max(ac["Tah"], ac["Tal"]), read_pj=pw["read_uw"], write_pj=pw["write_uw"],
                         standby_uw=pw["standby_uw"], corner=corner, files=(dim["file"], ac_file, pw_file)))
    return tuple(sorted(out, key=lambda m: m.words))


@dataclass(frozen=True)
class MacroModel:
    """A memory of ``depth`` x ``width`` bits with ports ``ports`` built from ``count`` = ``slices``
    x ``banks`` copies of ``macro`` (``macro_words`` x ``macro_bits``): their area (um^2), the
    design clock they allow (``fmax_mhz``: 1 / (accesses per cycle x the macro's Tcyc)), the read's
    clock-to-Q (``read_ns``), the energy of a read and of a write of the whole word (pJ: one bank's
    slices), the corner and the source of the figures."""

    depth: int
    width: int
    ports: str
    macro: str
    macro_words: int
    macro_bits: int
    slices: int
    banks: int
    count: int
    area_um2: float
    macro_tcyc_ns: float
    fmax_mhz: float
    read_ns: float
    read_pj: float
    write_pj: float
    corner: str
    source: str = field(repr=False)

    @property
    def bits(self):
        """The memory's bits, ``depth`` x ``width``."""
        return self.depth * self.width


def _positive(value, what):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"SRAM macro model: {what} {value!r}; expected a positive whole number")
    return value


def tile(depth, width, read_write_ports="1R1W", corner=CORNER):
    """The :class:`MacroModel` of a ``depth``-word, ``width``-bit memory with ports
    ``read_write_ports`` (a key of :data:`PORTS`: ``"1R1W"``, a read and a write every cycle, or
    ``"1RW"``) at ``corner``: of the tilings by one macro type, ``ceil(width / 8)`` slices x
    ``ceil(depth / words)`` banks, the one of least area (ties: fewer macros). Raises ValueError
    for a depth or width that is not a positive whole number, or unknown ports or corner."""
    _positive(depth, "depth")
    _positive(width, "width")
    if read_write_ports not in PORTS:
        raise ValueError(f"SRAM macro model: ports {read_write_ports!r}; expected one of {', '.join(PORTS)}")
    best = None
    for m in macros(corner):
        slices, banks = math.ceil(width / m.bits), math.ceil(depth / m.words)
        key = (slices * banks * m.area_um2, slices * banks)
        if best is None or key < best[0]:
            best = key, m, slices, banks
    _, m, slices, banks = best
    accesses = PORTS[read_write_ports]
    return MacroModel(depth=depth, width=width, ports=read_write_ports, macro=m.name, macro_words=m.words,
                      macro_bits=m.bits, slices=slices, banks=banks, count=slices * banks,
                      area_um2=slices * banks * m.area_um2, macro_tcyc_ns=m.tcyc_ns,
                      fmax_mhz=1000.0 / (accesses * m.tcyc_ns), read_ns=m.clock_to_q_ns,
                      read_pj=slices * m.read_pj, write_pj=slices * m.write_pj, corner=corner, source=source())


def is_macro(model):
    """True when the memory of ``model`` is a macro: its area below :data:`FF_UM2_PER_BIT` per bit."""
    return model.area_um2 < model.bits * FF_UM2_PER_BIT


@dataclass(frozen=True)
class MemoryMacro:
    """One memory of a design: its name, the synthesis block that holds it, ``depth`` x
    ``width``, whether it is a macro (:func:`is_macro`), its flip-flop estimate (um^2:
    :data:`FF_UM2_PER_BIT` per bit) and its :class:`MacroModel` (also when it is not a macro)."""

    name: str
    block: str
    depth: int
    width: int
    macro: bool
    ff_model_um2: float
    model: MacroModel

    @property
    def bits(self):
        """``depth`` x ``width``."""
        return self.depth * self.width


def memory(name, block, depth, width, read_write_ports="1R1W", corner=CORNER):
    """The :class:`MemoryMacro` of one memory (parameters as :func:`tile`; ``block`` its block)."""
    model = tile(depth, width, read_write_ports, corner)
    return MemoryMacro(name=name, block=block, depth=depth, width=width, macro=is_macro(model),
                       ff_model_um2=depth * width * FF_UM2_PER_BIT, model=model)


def learner_memories(rows, cols, n_actions, q_bits, tile_bits=TILE_BITS, corner=CORNER):
    """The memories of the pipelined learner (:class:`gateware.learn.pipelined.PipelinedLearner`)
    for a ``rows`` x ``cols`` grid, ``n_actions`` actions, W = ``q_bits`` and ``tile_bits``-bit
    environment words (2; 3 with walls), without synthesis, each with the memory map's depth
    (:class:`qaccel.memmap.MemMap`): the Q table (block ``q_ram``, one row of n_actions x W bits per
    address), 1R1W (a row read and an entry written every cycle), and the environment (``env_sram``),
    1RW (read every cycle; written by the host only while the learner is idle)."""
    depth = _depth(rows, cols, n_actions, q_bits, tile_bits)
    return [memory("Q table", "q_ram", depth, n_actions * q_bits, "1R1W", corner),
            memory("environment", "env_sram", depth, tile_bits, "1RW", corner)]


def _depth(rows, cols, n_actions, q_bits, tile_bits):
    """The memory map's depth of a ``rows`` x ``cols`` grid, after checking every size is a positive
    whole number (ValueError naming the one that is not)."""
    for value, what in ((rows, "rows"), (cols, "cols"), (n_actions, "n_actions"), (q_bits, "q_bits"),
                        (tile_bits, "tile_bits")):
        _positive(value, what)
    return MemMap(rows, cols).depth


def eight_memories(rows, cols, n_actions, q_bits, tile_bits=TILE_BITS, corner=CORNER):
    """The memories of the eight-learner top (:class:`gateware.learn.eight.EightLearners`, docs/spec.md
    9.7) for a ``rows`` x ``cols`` grid, ``n_actions`` actions, W = ``q_bits`` and ``tile_bits``-bit
    environment words, without synthesis: its :data:`~gateware.learn.eight.AGENTS` (8) Q banks
    (:class:`gateware.blocks.banks.Banks`), one per learner, each its own memory of the memory map's
    depth (``2 ** addr_bits`` rows of n_actions x W bits), 1R1W (read at most once and written at most
    once a cycle), all eight in the one synthesis block ``qbanks`` (with their read registers and read
    multiplexers); and the environment (block ``env``), 1RW (read while the top runs, written by the
    host only while it is idle). With walls (``tile_bits`` 3, :data:`qaccel.tiles.WALL_TILE_BITS`:
    the top's words are 3 bits exactly when the map has walls) also the environment's copy that reads
    the tile under the agent (block ``env_here``), 1RW."""
    depth = _depth(rows, cols, n_actions, q_bits, tile_bits)
    out = [memory(f"Q bank {k}", "qbanks", depth, n_actions * q_bits, "1R1W", corner) for k in range(AGENTS)]
    out.append(memory("environment", "env", depth, tile_bits, "1RW", corner))
    if tile_bits == WALL_TILE_BITS:
        out.append(memory("environment copy (walls)", "env_here", depth, tile_bits, "1RW", corner))
    return out


@dataclass(frozen=True)
class MacroTotals:
    """The memories that are macros, together: ``count`` macros of ``area_um2``; the design clock
    they allow (``fmax_mhz``, the slowest; None without a macro), the latest clock-to-Q
    (``read_ns``), and the energy of one read and one write of every one's word (pJ)."""

    memories: int
    count: int
    area_um2: float
    fmax_mhz: float | None
    read_ns: float | None
    read_pj: float
    write_pj: float


def totals(mems):
    """The :class:`MacroTotals` of the macros among ``mems`` (:class:`MemoryMacro` objects)."""
    ms = [x.model for x in mems if x.macro]
    return MacroTotals(memories=len(ms), count=sum(m.count for m in ms),
                       area_um2=sum((m.area_um2 for m in ms), 0.0),
                       fmax_mhz=min((m.fmax_mhz for m in ms), default=None),
                       read_ns=max((m.read_ns for m in ms), default=None),
                       read_pj=sum((m.read_pj for m in ms), 0.0), write_pj=sum((m.write_pj for m in ms), 0.0))
