"""SRAM1: the environment memory (thesis section 3.5.1 (i))."""

from amaranth.hdl import Module
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import Out

from qaccel import ecc as code
from qaccel.memmap import MemMap
from qaccel.tiles import TILE_BITS, Tile

from gateware.blocks.sram import add_sram


def ecc_members(ecc):
    """The status members an SRAM with code ``ecc`` has (docs/spec.md section 10.1): none for
    ``"none"``; else ``ecc_corrected`` and ``ecc_uncorrectable``, ``Out(1)`` each, the decoder's
    verdict on the word at ``rd.data``."""
    code.check_mode(ecc)
    return {} if ecc == "none" else {"ecc_corrected": Out(1), "ecc_uncorrectable": Out(1)}


class EnvSRAM(wiring.Component):
    """The environment: one tile code (:class:`qaccel.tiles.Tile`) per grid cell, 2 bits wide (3
    for a map with walls, docs/spec.md section 11.1).

    The address of cell (a, b) is ``(a << col_bits) | b``
    (:class:`qaccel.memmap.MemMap`); words that belong to no cell hold an
    obstacle code unless ``init`` says otherwise.

    Parameters
    ----------
    rows, cols : int
        Grid size (1..32 each); the depth is ``MemMap(rows, cols).depth``.
    init : list of int, optional
        Initial contents in address order, e.g. :attr:`qaccel.pack.Image.env`
        (plain ints or anything ``int()`` accepts; missing words are obstacles).
    sync_read : bool
        False (the thesis top): the read port is asynchronous. True (the
        pipelined top, :mod:`gateware.tops.pipelined`): it is synchronous, as a
        block RAM's: ``rd.data`` is the word at the ``rd.addr`` of the previous
        clock edge at which ``rd.en`` was 1 (held otherwise), so Yosys can map
        the memory to iCE40/ECP5 block RAM.
    tile_bits : int
        The word width: 2 (the thesis codes, the default) or 3 (a map with walls; unused words then
        hold ``W``).
    ecc : str
        The code of the stored words (docs/spec.md section 10.1, :func:`~gateware.blocks.sram.add_sram`):
        ``"none"`` (default, the plain memory), ``"parity"`` or ``"secded"``.

    Members
    -------
    rd : ``Out(memory.ReadPort.Signature(addr_width=addr_bits, shape=2))``
        ``ReadPort.Signature`` is written from the memory's side, so ``Out`` keeps
        its members' directions: ``addr`` and ``en`` are inputs, ``data`` an output.
        Asynchronous (combinational) read port: ``rd.data`` is the word at
        ``rd.addr`` in the same cycle, so the accelerator can read the tile
        under the target of a move in the cycle it computes the move.
        ``rd.en`` is ignored (always enabled). With ``sync_read`` see above.
    wr : ``Out(memory.WritePort.Signature(addr_width=addr_bits, shape=2))``
        Synchronous write port: with ``wr.en`` set, ``wr.data`` is stored at
        ``wr.addr`` at the clock edge and seen by ``rd`` from the next cycle on.
    ecc_corrected, ecc_uncorrectable : ``Out(1)``, only with ``ecc`` other than ``"none"``
        The decoder's verdict on the word at ``rd.data`` (combinational).

    ``memory`` is the ``lib.memory.Memory`` of the last :meth:`elaborate` (None before): its
    ``data`` holds the stored (encoded) words, which the fault campaign flips from the simulator.
    """

    def __init__(self, rows, cols, init=None, sync_read=False, ecc="none", tile_bits=TILE_BITS):
        self.tile_bits = tile_bits
        self.sync_read = bool(sync_read)
        self.ecc = ecc
        self.memory = None
        self.memmap = MemMap(rows, cols)
        depth = self.memmap.depth
        words = [int(Tile.O if tile_bits == TILE_BITS else Tile.W)] * depth
        if init is not None:
            init = [int(w) for w in init]
            if len(init) > depth:
                raise ValueError(f"EnvSRAM: {len(init)} init words for a depth of {depth}")
            if any(not 0 <= w < (1 << tile_bits) for w in init):
                raise ValueError(f"EnvSRAM: init words must be {tile_bits}-bit tile codes 0..{(1 << tile_bits) - 1}")
            words[:len(init)] = init
        self.init = words
        ab = self.memmap.addr_bits
        super().__init__({
            "rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=tile_bits)),
            "wr": Out(memory.WritePort.Signature(addr_width=ab, shape=tile_bits)),
            **ecc_members(ecc),
        })

    def elaborate(self, platform):
        m = Module()
        status = None if self.ecc == "none" else (self.ecc_corrected, self.ecc_uncorrectable)
        self.memory = add_sram(m, self.tile_bits, self.memmap.depth, self.init, self.rd, self.wr, self.sync_read,
                               self.ecc, status)
        return m
