"""The Q-table memory of on-chip learning (docs/spec.md section 9.1), optionally with a code per entry (section 10.1)."""

from amaranth.hdl import Cat, Module, signed
from amaranth.lib import data, memory, wiring
from amaranth.lib.wiring import Out

from qaccel import ecc as code
from qaccel.memmap import MemMap

from gateware.ecc.code import EccDecoder, EccEncoder
from gateware.blocks.env_sram import ecc_members


class QTableMemory(wiring.Component):
    """One row of ``n_actions`` signed W-bit values per grid cell.

    Addressed like the SRAMs, ``(a << col_bits) | b``
    (:class:`qaccel.memmap.MemMap`), so the maximum and the argmax of a state's
    row come from one read. Words that belong to no cell are never read by
    a step (the policy write-back reads every address and writes their
    policy word from them); they start at 0.

    Parameters
    ----------
    rows, cols : int
        Grid size (1..32 each).
    n_actions : int
        4 or 8: the elements of a row.
    q_bits : int
        W.
    init : list of list of int, optional
        Initial rows in address order (signed W-bit values); missing rows are 0.
    ecc : str
        The code of the stored entries (docs/spec.md section 10.1): ``"none"`` (default, the plain
        memory), ``"parity"`` or ``"secded"``. Each entry is a word of its own (W data bits plus
        its check bits), encoded on both write ports and decoded on the read port, so an entry
        write stays one write.

    Members
    -------
    rd : ``Out(memory.ReadPort.Signature(addr_width, shape=ArrayLayout(signed(W), n)))``
        Asynchronous read of a whole row (``rd.en`` is ignored).
    wr_a, wr_b : ``Out(memory.WritePort.Signature(..., granularity=1))``
        Two synchronous write ports; ``en`` has one bit per element, so each
        port writes one entry (or, with every bit set, a whole row). Stored at
        the clock edge and seen by ``rd`` from the next cycle on. The two
        ports must not write the same element in the same cycle.
    ecc_corrected, ecc_uncorrectable : ``Out(1)``, only with ``ecc`` other than ``"none"``
        Some entry of the row at ``rd.data`` was corrected / is uncorrectable (combinational).

    ``memory`` is the ``lib.memory.Memory`` of the last :meth:`elaborate`: its ``data`` rows hold
    the stored entries (``ArrayLayout(unsigned(W + c), n)`` with a code).
    """

    def __init__(self, rows, cols, n_actions, q_bits, init=None, ecc="none"):
        self.memmap = MemMap(rows, cols)
        self.n_actions, self.q_bits = n_actions, q_bits
        self.ecc = ecc
        self.memory = None
        self.layout = data.ArrayLayout(signed(q_bits), n_actions)
        depth = self.memmap.depth
        words = [[0] * n_actions for _ in range(depth)]
        if init is not None:
            init = [[int(v) for v in row] for row in init]
            if len(init) > depth:
                raise ValueError(f"QTableMemory: {len(init)} init rows for a depth of {depth}")
            lo, hi = -(1 << (q_bits - 1)), (1 << (q_bits - 1)) - 1
            for row in init:
                if len(row) != n_actions or any(not lo <= v <= hi for v in row):
                    raise ValueError(f"QTableMemory: init rows must hold {n_actions} signed {q_bits}-bit values")
            words[:len(init)] = init
        self.init = words
        ab = self.memmap.addr_bits
        super().__init__({
            "rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.layout)),
            "wr_a": Out(memory.WritePort.Signature(addr_width=ab, shape=self.layout, granularity=1)),
            "wr_b": Out(memory.WritePort.Signature(addr_width=ab, shape=self.layout, granularity=1)),
            **ecc_members(ecc),
        })

    def elaborate(self, platform):
        m = Module()
        if self.ecc == "none":
            m.submodules.mem = mem = memory.Memory(shape=self.layout, depth=self.memmap.depth, init=self.init)
            rd = mem.read_port(domain="comb")
            m.d.comb += [rd.addr.eq(self.rd.addr), self.rd.data.eq(rd.data)]
            for port in (self.wr_a, self.wr_b):
                wr = mem.write_port(granularity=1)
                m.d.comb += [wr.addr.eq(port.addr), wr.data.eq(port.data), wr.en.eq(port.en)]
            self.memory = mem
            return m
        w, n, ecc = self.q_bits, self.n_actions, self.ecc
        mask = (1 << w) - 1
        stored = data.ArrayLayout(code.stored_bits(ecc, w), n)
        init = [[code.encode(ecc, w, v & mask) for v in row] for row in self.init]
        m.submodules.mem = mem = memory.Memory(shape=stored, depth=self.memmap.depth, init=init)
        self.memory = mem
        rd = mem.read_port(domain="comb")
        m.d.comb += rd.addr.eq(self.rd.addr)
        decoders = []
        for i in range(n):
            m.submodules[f"decoder_{i}"] = dec = EccDecoder(ecc, w)
            m.d.comb += [dec.word.eq(rd.data[i]), self.rd.data[i].eq(dec.data)]
            decoders.append(dec)
        m.d.comb += [self.ecc_corrected.eq(Cat(d.corrected for d in decoders).any()),
                     self.ecc_uncorrectable.eq(Cat(d.uncorrectable for d in decoders).any())]
        for name, port in (("a", self.wr_a), ("b", self.wr_b)):
            wr = mem.write_port(granularity=1)
            m.d.comb += [wr.addr.eq(port.addr), wr.en.eq(port.en)]
            for i in range(n):
                m.submodules[f"encoder_{name}_{i}"] = enc = EccEncoder(ecc, w)
                m.d.comb += [enc.data.eq(port.data[i]), wr.data[i].eq(enc.word)]
        return m
