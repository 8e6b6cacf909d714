"""A table of rows in banks, one memory per bank with one read port and one write port as a block RAM
has, behind two read ports and a write port that see one table: the Q banks of the eight-learner top, one
per learner (docs/spec.md section 9.7, docs/gateware.md "Eight learners")."""

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import Out


class Banks(wiring.Component):
    """``banks`` memories of ``2 ** addr_bits`` rows, addressed together as one table: an address is
    ``bank << addr_bits | row``. Two synchronous read ports (``rd_a``, ``rd_b``) and one write port
    (``wr``) as one ``lib.memory.Memory`` with them would have, for traffic in which the two reads of a
    cycle name different banks: the eight-learner ring's, whose stages hold different learners.

    Each bank is a plain ``lib.memory.Memory`` (``no_rw_check``) with one asynchronous read port and a
    reset-less register, which Yosys's ``memory_dff`` merges into the block RAM's synchronous read port
    (with its read enable), and one write port, so it maps to block RAM with no emulation in fabric
    (as :class:`gateware.learn.table_ram.TableRAM` does). Bank k reads at ``rd_a``'s row when ``rd_a``
    names bank k, else at ``rd_b``'s (``rd_a`` first: when both name one bank, only ``rd_b`` is
    wrong); each read port's data is the register of the bank it named, chosen by a register loaded
    as the read is. A write goes to the bank its address names, on the bank's own write port.

    Parameters
    ----------
    addr_bits : int
        Row address bits of one bank (its depth is ``2 ** addr_bits``).
    layout : ArrayLayout
        A row (``n`` entries).
    init : list of list of int
        Initial rows of the whole table, bank 0 first (at most ``banks << addr_bits``).
    banks : int
        The memories (8 in the top).

    Members
    -------
    rd_a, rd_b : ``Out(memory.ReadPort.Signature(bank_bits + addr_bits, shape=layout))``
        ``data`` in cycle t + 1 is the row at the ``addr`` of the last cycle t <= now with ``en``
        (a synchronous read: read-first against a write in the same cycle, as in simulation), when
        the two ports are enabled together (the ring's: both in a cycle it runs, or neither) and name
        different banks; a port not enabled while the other reads its bank sees that read.
    wr : ``Out(memory.WritePort.Signature(bank_bits + addr_bits, shape=layout, granularity=1))``
        ``en`` a bit per entry; stored at the clock edge.

    After ``elaborate``, ``memories`` are the banks' ``Memory`` objects (bank k is the submodule
    ``bank<k>``).
    """

    def __init__(self, addr_bits, layout, init, banks=8):
        self.addr_bits, self.layout, self.banks = addr_bits, layout, banks
        self.bank_bits = max(1, (banks - 1).bit_length())
        depth = 1 << addr_bits
        init = [list(row) for row in init]
        if len(init) > banks * depth:
            raise ValueError(f"Banks: {len(init)} init rows for {banks} banks of {depth}")
        self.init = [init[k * depth:(k + 1) * depth] for k in range(banks)]
        self.memories = []
        width = self.bank_bits + addr_bits
        super().__init__({
            "rd_a": Out(memory.ReadPort.Signature(addr_width=width, shape=layout)),
            "rd_b": Out(memory.ReadPort.Signature(addr_width=width, shape=layout)),
            "wr": Out(memory.WritePort.Signature(addr_width=width, shape=layout, granularity=1)),
        })

    def elaborate(self, platform):
        m = Module()
        ab = self.addr_bits
        ports = (self.rd_a, self.rd_b)
        regs = []
        self.memories = []
        for k in range(self.banks):
            hit_a, hit_b = (Signal(name=f"bank{k}_rd_{x}") for x in "ab")
            m.d.comb += [hit.eq(p.en & (p.addr[ab:] == k)) for hit, p in ((hit_a, self.rd_a), (hit_b, self.rd_b))]
            regs.append(self._bank(m, k, Mux(hit_a, self.rd_a.addr[:ab], self.rd_b.addr[:ab]), hit_a | hit_b,
                                   Mux(self.wr.addr[ab:] == k, self.wr.en, 0)))
        for i, p in enumerate(ports):
            sel = Signal(self.bank_bits, name=f"rd_{'ab'[i]}_bank")     # the bank read, registered as the read is
            with m.If(p.en):
                m.d.sync += sel.eq(p.addr[ab:])
            m.d.comb += p.data.eq(self._select(regs, sel))
        return m

    @staticmethod
    def _select(values, sel):
        """``values[sel]`` as a tree of 2:1 multiplexers on the bits of ``sel`` (``assign`` statements in
        Verilog: an ``always @*`` case, which a simulator runs only when an input changes, would leave
        the data unknown from time 0 until the bank or its register first changes, in Icarus)."""
        level = list(values)
        for bit in range(len(sel)):
            level = [Mux(sel[bit], level[j + 1], level[j]) if j + 1 < len(level) else level[j]
                     for j in range(0, len(level), 2)]
        return level[0]

    def _bank(self, m, k, rd_addr, rd_en, wr_en):
        """Add bank ``k`` to ``m``, read at ``rd_addr`` when ``rd_en`` and written (the entries of
        ``wr_en``) with ``wr``'s row and data; return its read register."""
        ab = self.addr_bits
        mem = memory.Memory(shape=self.layout, depth=1 << ab, init=self.init[k], attrs={"no_rw_check": 1})
        m.submodules[f"bank{k}"] = mem
        self.memories.append(mem)
        rp = mem.read_port(domain="comb")
        wp = mem.write_port(granularity=1)
        reg = Signal(self.layout, reset_less=True, name=f"bank{k}_rd")
        m.d.comb += [rp.addr.eq(rd_addr), wp.addr.eq(self.wr.addr[:ab]), wp.data.eq(self.wr.data), wp.en.eq(wr_en)]
        with m.If(rd_en):
            m.d.sync += reg.eq(rp.data)
        return reg
