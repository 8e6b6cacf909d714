"""Synthesis stand-ins for the pipelined learner's memories as macros (``qaccel flow --sweep``'s
learner rows, :mod:`qaccel.flow.learner_sweep`).

A memory that the SRAM macro model makes a macro (:func:`qaccel.synth.sram_macro.is_macro`) is not
synthesised: a 256x256 Q table is 4 Mbit of flip-flops. In its place the learner gets a block with
the memory's ports and ONE row of storage (:class:`RowStandIn`, the ``stand_in`` submodule of the
memory's block), as :class:`qaccel.flow.sweep.QMemoryMacro` does for the classic learner: the
write address's parity is folded into the data written, the read address's parity into the row
read, so every address, data and enable bit the learner drives reaches a register and synthesis
keeps all the logic that drives them. The stand-in is for synthesis only: its reads are not the
memory's.
"""

from amaranth.hdl import Module, Signal
from amaranth.lib import data, memory, wiring
from amaranth.lib.wiring import Out

from qaccel.tiles import TILE_BITS

from gateware.blocks.env_sram import EnvSRAM
from gateware.learn.table_ram import TableRAM

#: The memory blocks of :class:`~gateware.learn.pipelined.PipelinedLearner` a stand-in can replace.
STAND_INS = ("q_ram", "env_sram")

#: The submodule name of the storage stand-in inside a memory's block.
STAND_IN_SUBMODULE = "stand_in"


def stand_in_block(block):
    """The synthesis block path of the storage stand-in inside memory block ``block`` (e.g. ``"q_ram"``)."""
    return f"{block}.{STAND_IN_SUBMODULE}"


class RowStandIn(wiring.Component):
    """One row of storage behind a synchronous read port and a write port, standing in for a memory
    macro in synthesis.

    Parameters
    ----------
    addr_bits : int
        Address width of both ports.
    shape : int or ``data.ArrayLayout``
        The word; an ``ArrayLayout`` gets a write-enable bit per element (granularity 1), an int one bit.

    Members
    -------
    rd : ``Out(memory.ReadPort.Signature(addr_bits, shape))``
        ``rd.data`` is a reset-less register (a macro's output register), loaded at each edge where
        ``rd.en`` is 1 with the stored row XOR the parity of ``rd.addr`` (on every bit).
    wr : ``Out(memory.WritePort.Signature(addr_bits, shape, ...))``
        At an edge, each enabled element of the row takes ``wr.data``'s element XOR the parity of ``wr.addr``.
    """

    def __init__(self, addr_bits, shape):
        self.shape = shape
        array = isinstance(shape, data.ArrayLayout)
        self.entries = shape.length if array else 1
        self.width = data.Layout.cast(shape).size if array else int(shape)
        super().__init__({
            "rd": Out(memory.ReadPort.Signature(addr_width=addr_bits, shape=shape)),
            "wr": Out(memory.WritePort.Signature(addr_width=addr_bits, shape=shape,
                                                 **({"granularity": 1} if array else {}))),
        })

    def elaborate(self, platform):
        m = Module()
        ew = self.width // self.entries
        row = Signal(self.width, name="row")
        fold = self.wr.addr.xor().replicate(ew)
        wdata = self.wr.data.as_value() if self.entries > 1 else self.wr.data
        for k in range(self.entries):
            with m.If(self.wr.en[k]):
                m.d.sync += row[k * ew:(k + 1) * ew].eq(wdata[k * ew:(k + 1) * ew] ^ fold)
        rd_data = Signal(self.width, reset_less=True, name="rd_data")
        with m.If(self.rd.en):
            m.d.sync += rd_data.eq(row ^ self.rd.addr.xor().replicate(self.width))
        m.d.comb += self.rd.data.eq(rd_data)
        return m


def _connect(m, block, st, rd_en):
    m.d.comb += [st.rd.addr.eq(block.rd.addr), st.rd.en.eq(rd_en),
                 st.wr.addr.eq(block.wr.addr), st.wr.data.eq(block.wr.data), st.wr.en.eq(block.wr.en)]


class TableRAMStandIn(TableRAM):
    """:class:`~gateware.learn.table_ram.TableRAM` (same parameters, members and forward register)
    with its memory and read register replaced by a :class:`RowStandIn` (submodule ``stand_in``);
    ``init`` is accepted and ignored, ``memory`` stays None."""

    def _storage(self, m):
        m.submodules[STAND_IN_SUBMODULE] = st = RowStandIn(self.memmap.addr_bits, self.layout)
        _connect(m, self, st, 1)         # TableRAM reads a row every cycle
        return st.rd.data


class EnvSRAMStandIn(EnvSRAM):
    """:class:`~gateware.blocks.env_sram.EnvSRAM` with ``sync_read`` (same parameters and members)
    as a :class:`RowStandIn` (submodule ``stand_in``): ``rd.data`` is loaded where ``rd.en`` is 1.
    ``init`` is checked and ignored. Raises ValueError for ``sync_read`` False (a macro's read is
    synchronous) or a memory code other than ``"none"``."""

    def __init__(self, rows, cols, init=None, sync_read=True, ecc="none", tile_bits=TILE_BITS):
        if not sync_read:
            raise ValueError("EnvSRAMStandIn: sync_read must be True (a macro's read is synchronous)")
        if ecc != "none":
            raise ValueError(f"EnvSRAMStandIn: ecc {ecc!r}; the stand-in has no memory code, expected 'none'")
        super().__init__(rows, cols, init, sync_read=True, ecc="none", tile_bits=tile_bits)

    def elaborate(self, platform):
        m = Module()
        m.submodules[STAND_IN_SUBMODULE] = st = RowStandIn(self.memmap.addr_bits, self.tile_bits)
        _connect(m, self, st, self.rd.en)
        m.d.comb += self.rd.data.eq(st.rd.data)
        return m
