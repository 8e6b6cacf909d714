"""The memory both SRAMs (environment, policy) are built on: one write port, one read port."""

from amaranth.hdl import Signal
from amaranth.lib import memory


def add_sram(m, shape, depth, init, rd, wr, sync_read):
    """Add to ``m`` a ``lib.memory.Memory`` of ``depth`` words of ``shape`` with contents ``init``,
    its synchronous write port driven by ``wr`` and its read port by ``rd`` (``ReadPort`` and
    ``WritePort`` signature members, memory side). Returns the memory.

    ``sync_read`` False: ``rd.data`` is the word at ``rd.addr`` (asynchronous read, ``rd.en``
    ignored). True: ``rd.data`` is a register, loaded at each clock edge where ``rd.en`` is 1
    with the word at ``rd.addr`` as it was before that edge's write (the read of a block RAM).
    It is written as an asynchronous read plus a reset-less register, which Yosys merges into a
    block RAM read port (or LUT RAM, or flip-flops, as the target and size suggest; the FPGA flow
    forces block RAM on the iCE40, :func:`qaccel.synth.fpga.fpga_script`). The memory carries
    ``no_rw_check``: the accelerators never read and write it in the same cycle (writes only
    while idle, docs/spec.md section 6.1), so Yosys need not emulate read-first collisions.
    """
    attrs = {"no_rw_check": 1} if sync_read else None
    m.submodules.mem = mem = memory.Memory(shape=shape, depth=depth, init=init, attrs=attrs)
    port = mem.read_port(domain="comb")
    w = mem.write_port()
    m.d.comb += [port.addr.eq(rd.addr), w.addr.eq(wr.addr), w.data.eq(wr.data), w.en.eq(wr.en)]
    if sync_read:
        data = Signal.like(rd.data, reset_less=True, name="rd_data")
        with m.If(rd.en):
            m.d.sync += data.eq(port.data)
        m.d.comb += rd.data.eq(data)
    else:
        m.d.comb += rd.data.eq(port.data)
    return mem
