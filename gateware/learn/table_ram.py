"""The Q table of the pipelined learner in block RAM or SRAM (docs/spec.md section 9.9): one
synchronous read port and one write port, as iCE40 EBR, ECP5 DP16KD and SRAM macros have."""

from amaranth.hdl import Module, Mux, Signal, signed
from amaranth.lib import data, memory, wiring
from amaranth.lib.wiring import Out

from qaccel.memmap import MemMap

#: The single-port form's memory: its name (the Yosys MEMID by which the FPGA flow drops its initial
#: contents, :data:`qaccel.synth.fpga.PRE_SYNTH`: SPRAM has none) and its ``ram_style`` (SPRAM).
SPRAM_NAME = "spram"
SPRAM_STYLE = "huge"


class TableRAM(wiring.Component):
    """``depth`` rows of ``n_actions`` signed W-bit entries, read a row at a time, written an entry
    (or, from the host, a whole row) at a time.

    The memory itself is a plain ``lib.memory.Memory`` with one read port (asynchronous, and a
    reset-less register Yosys merges into it: a synchronous read, don't-care on a collision with the
    write, ``no_rw_check``) and one write port, so Yosys maps it to block RAM with no read-first
    logic around it; the last write is kept in a register (the *forward* register) and patched into
    the row read at its address, so the port as the learner sees it is write-first: a row read in
    cycle t + 1 holds every write up to the clock edge that ends cycle t, the one at that edge
    included.

    Parameters
    ----------
    rows, cols : int
        Grid size (1..256 each); addresses ``(a << col_bits) | b`` (:class:`qaccel.memmap.MemMap`).
    n_actions : int
        4 or 8: the entries of a row.
    q_bits : int
        W.
    init : list of list of int, optional
        Initial rows in address order (default: none, which leaves the memory without initial
        contents, as an SPRAM or an SRAM macro is; the simulator then starts it at zero).
    single_port : bool
        One address for the read and the write (docs/spec.md 9.9, "The single-port form"): in a cycle
        with a write (any bit of ``wr.en``) the memory is addressed at ``wr.addr`` and the row read
        is lost (``rd.data`` of the next cycle is not the row at ``rd.addr``); otherwise at
        ``rd.addr``. Yosys maps this memory to iCE40 SPRAM (``SB_SPRAM256KA``, which has one port).
        Default False: the two ports apart.

    Members
    -------
    rd : ``Out(memory.ReadPort.Signature(addr_width, shape=ArrayLayout(signed(W), n)))``
        ``rd.data`` in cycle t + 1 is the row at the ``rd.addr`` of cycle t (``rd.en`` ignored:
        a row is read every cycle).
    wr : ``Out(memory.WritePort.Signature(addr_width, shape=..., granularity=1))``
        ``en`` has a bit per entry; stored at the clock edge.
    raw, fw_value, fw_hit : ``Out``
        The read before its patch, the forwarded value and the entries it replaces (registers, for a
        reader that applies the patch itself: :class:`~gateware.learn.row_argmax.RowArgmax` ``forward``).
        ``fw_value`` is entry 0 of the last write: an entry write repeats its value on every entry
        (one bit of ``fw_hit`` set); after a whole-row write every bit is set and only ``rd.data``
        is right (the learner reads through ``rd.data`` in the cycle after a host write: its first step).
    """

    def __init__(self, rows, cols, n_actions, q_bits, init=None, *, single_port=False):
        self.memmap = MemMap(rows, cols)
        self.single_port = bool(single_port)
        self.n_actions, self.q_bits = n_actions, q_bits
        self.layout = data.ArrayLayout(signed(q_bits), n_actions)
        self.init = None if init is None else [[int(v) for v in row] for row in init]
        if self.init is not None and len(self.init) > self.memmap.depth:
            raise ValueError(f"TableRAM: {len(self.init)} init rows for a depth of {self.memmap.depth}")
        self.memory = None
        ab = self.memmap.addr_bits
        super().__init__({
            "rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.layout)),
            "wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.layout, granularity=1)),
            "raw": Out(self.layout), "fw_value": Out(signed(q_bits)), "fw_hit": Out(n_actions),
        })

    def elaborate(self, platform):
        m = Module()
        n = self.n_actions
        raw = self._storage(m)
        # the forward register: the last write, and per entry whether it hit the row being read
        # (compared as the addresses are presented, so each entry of the read goes through one 2:1 mux
        # selected by a register)
        hit = Signal(n, name="fw_hit")
        fw_data = Signal(self.layout, name="fw_data")
        m.d.sync += [hit.eq(Mux(self.rd.addr == self.wr.addr, self.wr.en, 0)), fw_data.eq(self.wr.data)]
        fw_value = Signal(signed(self.q_bits), name="fw_value")   # an entry write repeats its value
        m.d.sync += fw_value.eq(self.wr.data[0])
        for i in range(n):
            m.d.comb += self.rd.data[i].eq(Mux(hit[i], fw_data[i], raw[i]))
        m.d.comb += [self.raw.eq(raw), self.fw_value.eq(fw_value), self.fw_hit.eq(hit)]
        return m

    def _storage(self, m):
        """Add the memory and its read register to ``m``; return the register (the row at the read
        address of the previous cycle, before the forward register's patch)."""
        # no_rw_check: a read of the row written at the same edge may return anything in the entries
        # written (the forward register of :meth:`elaborate` replaces each), so Yosys adds no read-first logic
        attrs = {"no_rw_check": 1, **({"ram_style": SPRAM_STYLE} if self.single_port else {})}
        mem = memory.Memory(shape=self.layout, depth=self.memmap.depth, init=self.init or [], attrs=attrs)
        m.submodules[SPRAM_NAME if self.single_port else "mem"] = mem
        self.memory = mem
        # the read: an asynchronous port and a reset-less register, which Yosys's memory_dff merges into
        # the block RAM's synchronous read port (collisions marked don't-care, as no_rw_check asks; on a
        # lib.memory synchronous port the attribute is not seen and Yosys emulates read-first in fabric)
        rp = mem.read_port(domain="comb")
        wp = mem.write_port(granularity=1)
        raw = Signal(self.layout, reset_less=True, name="rd_reg")
        rd_addr, wr_addr = self.rd.addr, self.wr.addr
        if self.single_port:             # one address, SPRAM's one port: a write or a read each cycle
            rd_addr = wr_addr = Signal.like(self.rd.addr, name="port_addr")
            m.d.comb += rd_addr.eq(Mux(self.wr.en.any(), self.wr.addr, self.rd.addr))
        m.d.comb += [rp.addr.eq(rd_addr),
                     wp.addr.eq(wr_addr), wp.data.eq(self.wr.data), wp.en.eq(self.wr.en)]
        m.d.sync += raw.eq(rp.data)
        return raw
