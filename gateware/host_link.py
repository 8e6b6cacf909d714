"""HostLink: the protocol engine between the UART and the accelerator (docs/uart.md).

It receives command frames (:class:`gateware.frames.FrameReceiver`), executes
them on :class:`gateware.top.QAccelerator` through the accelerator's own ports
(``env_wr``, ``policy_wr``, the run configuration, ``start``, ``results``,
``busy``/``done``/``wr_ignored``), and sends one reply frame per command and one
record frame per episode (:class:`gateware.frames.FrameSender`).
"""

import enum

from amaranth.hdl import Cat, Const, Module, Mux, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from .frames import Error, FrameReceiver, FrameSender

#: docs/uart.md version this engine implements (the first byte of the INFO reply).
PROTOCOL_VERSION = 1


class Command(enum.IntEnum):
    """Command frame types, host to board (docs/uart.md, "Commands")."""

    INFO = 0x01
    WRITE_ENV = 0x02
    WRITE_POLICY = 0x03
    CONFIG = 0x04
    START = 0x05
    CREDIT = 0x06
    STATUS = 0x07


class Reply(enum.IntEnum):
    """Frame types board to host besides OK replies, which are ``OK | command``."""

    OK = 0x80
    ERROR = 0xC0
    RECORD = 0xC1


#: The CONFIG payload: (field, bytes), little-endian, in this order (17 bytes).
CONFIG_FIELDS = (("episodes", 4), ("max_steps", 4), ("start_a", 1), ("start_b", 1),
                 ("epsilon", 2), ("seed", 4), ("slippery", 1))
CONFIG_BYTES = sum(n for _, n in CONFIG_FIELDS)
#: Bytes of the STATUS reply: flags, credits (2), records sent (4), cycles (4).
STATUS_BYTES = 11


def word_bytes(bits):
    """Bytes one memory word of ``bits`` bits takes in a WRITE frame (little-endian)."""
    return (bits + 7) // 8


def info_payload(accel, clk_hz, divisor, timeout):
    """The INFO reply's bytes: version, rows, cols, actions, policy word bits, episode bits,
    step bits, record bytes, then the clock in Hz, the UART divisor and the frame time-out in
    cycles (each 4 bytes, little-endian)."""
    head = [PROTOCOL_VERSION, accel.rows, accel.cols, accel.n_actions, accel.word_bits,
            accel.episode_bits, accel.step_bits, record_bytes(accel)]
    return bytes(head) + b"".join(int(v).to_bytes(4, "little") for v in (clk_hz, divisor, timeout))


def record_bytes(accel):
    """Bytes of a RECORD payload: the record struct (docs/spec.md section 5.1), little-endian."""
    return (accel.record_layout.size + 7) // 8


class _Reply(enum.IntEnum):
    EMPTY = 0
    INFO = 1
    STATUS = 2
    ERROR = 3


class HostLink(wiring.Component):
    """Executes host commands on a :class:`~gateware.top.QAccelerator` and streams its records.

    Parameters
    ----------
    accel : QAccelerator
        The accelerator it drives (built with ``trace=False``); only its
        signature and sizes are used here, the caller connects ``acc`` to it.
    clk_hz : int
        The clock frequency, reported by INFO.
    divisor : int
        The UART's clock cycles per bit, reported by INFO.
    timeout : int
        The frame time-out in clock cycles (:class:`~gateware.frames.FrameReceiver`).

    Members
    -------
    rx : ``In(stream.Signature(8))``, rx_error : ``In(1)``
        Bytes (and lost-character pulses) from :class:`gateware.uart.UARTRx`.
    tx : ``Out(stream.Signature(8))``
        Bytes to :class:`gateware.uart.UARTTx`.
    acc : ``In(accel.signature)``
        The accelerator's ports seen from the other side: connect with
        ``wiring.connect(m, link.acc, accel)``.
    configured : ``Out(1)``
        A CONFIG was accepted since reset.

    Behaviour (docs/uart.md): a good frame is checked completely (length,
    state, every field) before anything is written; a frame with an error is
    answered by an ERROR reply and changes nothing. Records are sent only
    against credits (back-pressure): while the host has granted none, the
    accelerator's ``results.ready`` is 0 and it waits, losing nothing. A
    record is taken from the accelerator in the cycle its frame's last byte
    is handed to the UART; replies go before records.

    Timing: a command of n payload bytes takes about 4 n + 10 cycles from its
    event to its reply being queued (two passes over the payload, 2 cycles a
    byte); ``cycles`` of STATUS counts from the cycle ``start`` is pulsed
    (cycle 0) to the first cycle ``done`` is 1, as docs/spec.md section 8.2.
    """

    def __init__(self, accel, clk_hz, divisor, timeout):
        if getattr(accel, "has_trace", False):
            raise ValueError("HostLink: build the accelerator with trace=False")
        self.accel = accel
        self.clk_hz, self.divisor, self.timeout = int(clk_hz), int(divisor), int(timeout)
        self.info = info_payload(accel, clk_hz, divisor, timeout)
        self.record_bytes = record_bytes(accel)
        super().__init__({
            "rx": In(stream.Signature(8)), "rx_error": In(1),
            "tx": Out(stream.Signature(8)),
            "acc": In(accel.signature),
            "configured": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        acc, accel = self.acc, self.accel
        m.submodules.receiver = rcv = FrameReceiver(self.timeout)
        m.submodules.sender = snd = FrameSender()
        wiring.connect(m, wiring.flipped(self.rx), rcv.rx)
        m.d.comb += rcv.rx_error.eq(self.rx_error)
        wiring.connect(m, wiring.flipped(self.tx), snd.tx)

        ev = rcv.event
        cmd, length = ev.payload.cmd, ev.payload.length
        byte = rcv.buf.data

        # --- run state: configuration, credits, counters ------------------------------------
        cfg = {name: Signal.like(getattr(acc, name), name=f"cfg_{name}") for name, _ in CONFIG_FIELDS}
        m.d.comb += [getattr(acc, name).eq(sig) for name, sig in cfg.items()]
        configured = Signal()
        m.d.comb += self.configured.eq(configured)
        credits = Signal(16)
        records = Signal(32)
        cycles = Signal(32)
        cycles_snap = Signal(32)
        with m.If(acc.start):
            m.d.sync += cycles.eq(1)
        with m.Elif(acc.busy):
            m.d.sync += cycles.eq(cycles + 1)

        # --- the reply being built and the sender's arbitration -----------------------------
        reply_pending = Signal()
        reply_kind = Signal(_Reply)
        reply_type = Signal(8)
        reply_len = Signal(8)
        err_code = Signal(8)
        err_cmd = Signal(8)

        def reply(kind, rtype, rlen, code=0):
            m.d.sync += [reply_pending.eq(1), reply_kind.eq(kind), reply_type.eq(rtype), reply_len.eq(rlen)]
            if kind == _Reply.ERROR:
                m.d.sync += [err_code.eq(code), err_cmd.eq(cmd)]

        owner = Signal(2)          # 0 none, 1 a reply, 2 a record
        with m.If(owner == 0):
            with m.If(reply_pending):
                m.d.sync += owner.eq(1)
            with m.Elif(acc.results.valid & (credits != 0)):
                m.d.sync += owner.eq(2)
        m.d.comb += snd.frame.valid.eq(owner != 0)
        with m.If(owner == 1):
            m.d.comb += [snd.frame.payload.type.eq(reply_type), snd.frame.payload.length.eq(reply_len)]
        with m.Else():
            m.d.comb += [snd.frame.payload.type.eq(Reply.RECORD),
                         snd.frame.payload.length.eq(self.record_bytes)]
        record_sent = Signal()
        m.d.comb += [record_sent.eq((owner == 2) & snd.frame.ready), acc.results.ready.eq(record_sent)]
        with m.If(snd.frame.ready):
            m.d.sync += owner.eq(0)
            with m.If(owner == 1):
                m.d.sync += reply_pending.eq(0)
        with m.If(record_sent):
            m.d.sync += records.eq(records + 1)

        # payload bytes for the sender
        rec_bits = Cat(acc.results.payload.as_value(), Const(0, 8 * self.record_bytes))
        status = Cat(acc.busy, acc.done, acc.wr_ignored, configured, Const(0, 4), credits, records, cycles_snap)
        with m.If(owner == 2):
            with m.Switch(snd.index):
                for i in range(self.record_bytes):
                    with m.Case(i):
                        m.d.comb += snd.byte.eq(rec_bits[8 * i:8 * i + 8])
        with m.Else():
            with m.Switch(reply_kind):
                with m.Case(_Reply.INFO):
                    with m.Switch(snd.index):
                        for i, b in enumerate(self.info):
                            with m.Case(i):
                                m.d.comb += snd.byte.eq(b)
                with m.Case(_Reply.STATUS):
                    with m.Switch(snd.index):
                        for i in range(STATUS_BYTES):
                            with m.Case(i):
                                m.d.comb += snd.byte.eq(status[8 * i:8 * i + 8])
                with m.Case(_Reply.ERROR):
                    m.d.comb += snd.byte.eq(Mux(snd.index == 0, err_code, err_cmd))

        # --- credits: granted by START and CREDIT, one spent per record ------------------------
        credit_set = Signal()
        credit_add = Signal()
        arg = Signal(16)           # payload bytes 0 and 1, little-endian
        with m.If(credit_set):
            m.d.sync += credits.eq(arg)
        with m.Elif(credit_add):
            m.d.sync += credits.eq(credits + arg - record_sent)
        with m.Elif(record_sent):
            m.d.sync += credits.eq(credits - 1)

        # --- the executor: two passes over the payload (check, then commit) -----------------
        mm = accel.memmap
        ptr = Signal(8)
        commit = Signal()
        bad = Signal()             # a field out of range (VALUE)
        wb_env, wb_pol = word_bytes(2), word_bytes(accel.word_bits)
        word = Signal(8 * max(wb_env, wb_pol))
        sub = Signal(range(max(wb_env, wb_pol) + 1))
        waddr = Signal(16)
        nonzero = {name: Signal(name=f"nz_{name}") for name in ("episodes", "max_steps", "seed")}
        m.d.comb += [rcv.buf.addr.eq(ptr), rcv.buf.en.eq(1)]
        is_write = (cmd == Command.WRITE_ENV) | (cmd == Command.WRITE_POLICY)

        def begin_pass(m, second):
            m.d.sync += [ptr.eq(0), commit.eq(second), bad.eq(0), sub.eq(0)]
            m.d.sync += [nz.eq(0) for nz in nonzero.values()]

        def word_step(m, wbytes, bits, port):
            shifted = Cat(word[8:8 * wbytes], byte)       # the word with this byte shifted in
            with m.If(sub == wbytes - 1):
                m.d.sync += [sub.eq(0), waddr.eq(waddr + 1)]
                ok = (waddr < mm.depth) & ((shifted >> bits) == 0 if bits < 8 * wbytes else 1)
                with m.If(~ok):
                    m.d.sync += bad.eq(1)
                m.d.comb += [port.addr.eq(waddr), port.data.eq(shifted[:bits]), port.en.eq(commit & ok)]
            with m.Else():
                m.d.sync += [sub.eq(sub + 1), word[:8 * wbytes].eq(shifted)]

        def config_step(m):
            offset = 0
            with m.Switch(ptr):
                for name, nbytes in CONFIG_FIELDS:
                    sig = cfg[name]
                    for k in range(nbytes):
                        with m.Case(offset + k):
                            lo = 8 * k
                            if lo >= len(sig):
                                with m.If(byte != 0):
                                    m.d.sync += bad.eq(1)
                            else:
                                width = min(8, len(sig) - lo)
                                with m.If((byte >> width) != 0):
                                    m.d.sync += bad.eq(1)
                                with m.If(commit):
                                    m.d.sync += sig[lo:lo + width].eq(byte[:width])
                            if name in nonzero:
                                with m.If(byte != 0):
                                    m.d.sync += nonzero[name].eq(1)
                            if name in ("start_a", "start_b"):
                                limit = accel.rows if name == "start_a" else accel.cols
                                with m.If(byte >= limit):
                                    m.d.sync += bad.eq(1)
                    offset += nbytes

        with m.FSM():
            with m.State("IDLE"):
                with m.If(ev.valid & ~reply_pending):
                    begin_pass(m, False)
                    with m.If(ev.payload.error != 0):
                        reply(_Reply.ERROR, Reply.ERROR, 2, ev.payload.error)
                        m.next = "RELEASE"
                    with m.Else():
                        m.next = "DISPATCH"
            with m.State("DISPATCH"):
                legal = {
                    Command.INFO: length == 0, Command.STATUS: length == 0,
                    Command.WRITE_ENV: length >= 2, Command.WRITE_POLICY: length >= 2,
                    Command.CONFIG: length == CONFIG_BYTES,
                    Command.START: length == 2, Command.CREDIT: length == 2,
                }
                known = Signal()
                ok_len = Signal()
                with m.Switch(cmd):
                    for c, cond in legal.items():
                        with m.Case(c):
                            m.d.comb += [known.eq(1), ok_len.eq(cond)]
                needs_idle = is_write | (cmd == Command.CONFIG) | (cmd == Command.START)
                with m.If(~known):
                    reply(_Reply.ERROR, Reply.ERROR, 2, Error.UNKNOWN)
                    m.next = "RELEASE"
                with m.Elif(~ok_len):
                    reply(_Reply.ERROR, Reply.ERROR, 2, Error.LENGTH)
                    m.next = "RELEASE"
                with m.Elif(needs_idle & acc.busy):
                    reply(_Reply.ERROR, Reply.ERROR, 2, Error.BUSY)
                    m.next = "RELEASE"
                with m.Elif((cmd == Command.START) & ~configured):
                    reply(_Reply.ERROR, Reply.ERROR, 2, Error.STATE)
                    m.next = "RELEASE"
                with m.Elif(cmd == Command.INFO):
                    reply(_Reply.INFO, Reply.OK | Command.INFO, len(self.info))
                    m.next = "RELEASE"
                with m.Elif(cmd == Command.STATUS):
                    m.d.sync += cycles_snap.eq(cycles)
                    reply(_Reply.STATUS, Reply.OK | Command.STATUS, STATUS_BYTES)
                    m.next = "RELEASE"
                with m.Else():
                    m.next = "READ"
            with m.State("READ"):          # the buffer's read port shows byte ptr in the next cycle
                m.next = "USE"
            with m.State("USE"):
                with m.If(ptr == 0):
                    m.d.sync += arg[:8].eq(byte)
                with m.If(ptr == 1):
                    m.d.sync += [arg[8:].eq(byte), waddr.eq(Cat(arg[:8], byte))]
                with m.If(cmd == Command.CONFIG):
                    config_step(m)
                with m.If((cmd == Command.WRITE_ENV) & (ptr >= 2)):
                    word_step(m, wb_env, 2, acc.env_wr)
                with m.If((cmd == Command.WRITE_POLICY) & (ptr >= 2)):
                    word_step(m, wb_pol, accel.word_bits, acc.policy_wr)
                m.d.sync += ptr.eq(ptr + 1)
                with m.If(ptr + 1 == length):
                    m.next = "END"
                with m.Else():
                    m.next = "READ"
            with m.State("END"):
                nz_ok = nonzero["episodes"] & nonzero["max_steps"] & nonzero["seed"]
                credit_overflow = (credits + arg)[16]
                with m.If(is_write & (sub != 0)):
                    reply(_Reply.ERROR, Reply.ERROR, 2, Error.LENGTH)
                    m.next = "RELEASE"
                with m.Elif(bad | ((cmd == Command.CONFIG) & ~nz_ok)
                            | ((cmd == Command.CREDIT) & credit_overflow)):
                    reply(_Reply.ERROR, Reply.ERROR, 2, Error.VALUE)
                    m.next = "RELEASE"
                with m.Elif(~commit):
                    begin_pass(m, True)
                    m.next = "READ"
                with m.Else():
                    with m.If(cmd == Command.CONFIG):
                        m.d.sync += configured.eq(1)
                    with m.If(cmd == Command.START):
                        m.d.comb += [acc.start.eq(1), credit_set.eq(1)]
                        m.d.sync += records.eq(0)
                    with m.If(cmd == Command.CREDIT):
                        m.d.comb += credit_add.eq(1)
                    reply(_Reply.EMPTY, Reply.OK | cmd, 0)
                    m.next = "RELEASE"
            with m.State("RELEASE"):       # the reply is queued: free the receiver for the next frame
                m.d.comb += ev.ready.eq(1)
                m.next = "IDLE"
        return m
