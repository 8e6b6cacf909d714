"""SRAM2: the policy memory of "action:reward" words (thesis section 3.5.1 (ii), docs/spec.md section 6)."""

from amaranth.hdl import Module, signed
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import Out

from qaccel.actions import action_set
from qaccel.memmap import MemMap

from gateware.blocks.env_sram import ecc_members
from gateware.blocks.sram import add_sram


class ActionSRAM(wiring.Component):
    """The policy: one ``(action << V) | value`` word per grid cell (docs/spec.md section 6).

    Addressed like :class:`~gateware.blocks.env_sram.EnvSRAM` (``(a << col_bits) | b``).
    Words that belong to no cell are 0.

    Parameters
    ----------
    rows, cols : int
        Grid size (1..32 each); the depth is ``MemMap(rows, cols).depth``.
    n_actions : int
        4 or 8; the action field is A = 2 or 3 bits wide.
    value_bits : int
        V, the width of the value field (the "reward" of the thesis word).
    init : list of int, optional
        Initial contents in address order, e.g. :attr:`qaccel.pack.Image.policy`.
    sync_read : bool
        As for :class:`~gateware.blocks.env_sram.EnvSRAM`: False an asynchronous read
        port, True a synchronous (block-RAM) one whose ``rd.en`` is honoured.

    Members
    -------
    rd : ``Out(memory.ReadPort.Signature(addr_width=addr_bits, shape=A + V))``
        Read port of whole words: asynchronous, ``rd.en`` ignored (or synchronous with ``sync_read``).
        ``Out`` keeps the members' directions of ``ReadPort.Signature`` (written
        from the memory's side): ``addr``, ``en`` in, ``data`` out.
    wr : ``Out(memory.WritePort.Signature(addr_width=addr_bits, shape=A + V))``
        Synchronous write port (stored at the clock edge, read from the next cycle).
    action : ``Out(A)``
        The action field (the A most significant bits) of ``rd.data``, combinational.
    value : ``Out(signed(V))``
        The value field of ``rd.data`` (two's complement fixed point). The
        accelerator does not use it; it is there for debugging and for the
        future learning datapath.
    ecc_corrected, ecc_uncorrectable : ``Out(1)``, only with ``ecc`` other than ``"none"``
        As for :class:`~gateware.blocks.env_sram.EnvSRAM`; ``memory`` too.
    """

    def __init__(self, rows, cols, n_actions, value_bits, init=None, sync_read=False, ecc="none"):
        self.sync_read = bool(sync_read)
        self.ecc = ecc
        self.memory = None
        self.memmap = MemMap(rows, cols)
        self.actions = action_set(n_actions)
        self.value_bits = value_bits
        self.word_bits = self.actions.bits + value_bits
        depth = self.memmap.depth
        words = [0] * depth
        if init is not None:
            init = [int(w) for w in init]
            if len(init) > depth:
                raise ValueError(f"ActionSRAM: {len(init)} init words for a depth of {depth}")
            if any(not 0 <= w < (1 << self.word_bits) for w in init):
                raise ValueError(f"ActionSRAM: init words must fit {self.word_bits} bits")
            words[:len(init)] = init
        self.init = words
        ab = self.memmap.addr_bits
        super().__init__({
            "rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.word_bits)),
            "wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.word_bits)),
            "action": Out(self.actions.bits),
            "value": Out(signed(value_bits)),
            **ecc_members(ecc),
        })

    def elaborate(self, platform):
        m = Module()
        status = None if self.ecc == "none" else (self.ecc_corrected, self.ecc_uncorrectable)
        self.memory = add_sram(m, self.word_bits, self.memmap.depth, self.init, self.rd, self.wr, self.sync_read,
                               self.ecc, status)
        v = self.value_bits
        m.d.comb += [self.action.eq(self.rd.data[v:]), self.value.eq(self.rd.data[:v])]
        return m
