"""The memory both SRAMs (environment, policy) are built on: one write port, one read port, and
optionally a code (docs/spec.md section 10.1) between the ports and the stored words."""

from amaranth.hdl import Signal
from amaranth.lib import memory

from qaccel import ecc as code

from gateware.ecc.code import EccDecoder, EccEncoder


def add_sram(m, shape, depth, init, rd, wr, sync_read, ecc="none", status=None):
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

    ``ecc`` ``"parity"`` or ``"secded"`` (``shape`` then an int, the data bits k): the memory stores
    k + c bits per word, ``init`` encoded (:func:`qaccel.ecc.encode`), an :class:`EccEncoder` on
    the write data and an :class:`EccDecoder` on the word read (after the read register with
    ``sync_read``, so the register is still the block RAM's); ``status`` is the pair of 1-bit
    signals ``(corrected, uncorrectable)`` the decoder drives, for the word at ``rd.data``.
    With ``"none"`` the memory is exactly the plain one.
    """
    attrs = {"no_rw_check": 1} if sync_read else None
    if ecc != "none":
        k = shape
        init = [code.encode(ecc, k, w) for w in init]
        shape = code.stored_bits(ecc, k)
    m.submodules.mem = mem = memory.Memory(shape=shape, depth=depth, init=init, attrs=attrs)
    port = mem.read_port(domain="comb")
    w = mem.write_port()
    if ecc == "none":
        m.d.comb += [port.addr.eq(rd.addr), w.addr.eq(wr.addr), w.data.eq(wr.data), w.en.eq(wr.en)]
    else:
        m.submodules.encoder = enc = EccEncoder(ecc, k)
        m.d.comb += [port.addr.eq(rd.addr), w.addr.eq(wr.addr), enc.data.eq(wr.data), w.data.eq(enc.word),
                     w.en.eq(wr.en)]
    word = port.data
    if sync_read:
        word = (Signal.like(rd.data, reset_less=True, name="rd_data") if ecc == "none"
                else Signal(shape, reset_less=True, name="rd_data"))
        with m.If(rd.en):
            m.d.sync += word.eq(port.data)
    if ecc == "none":
        m.d.comb += rd.data.eq(word)
    else:
        m.submodules.decoder = dec = EccDecoder(ecc, k)
        corrected, uncorrectable = status
        m.d.comb += [dec.word.eq(word), rd.data.eq(dec.data),
                     corrected.eq(dec.corrected), uncorrectable.eq(dec.uncorrectable)]
    return mem
