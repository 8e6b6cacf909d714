"""The frames of the host link (docs/uart.md): a receiver that checks them and a sender that builds them.

A frame is ``SYNC TYPE LEN PAYLOAD[LEN] CRC_HI CRC_LO``: the byte :data:`SYNC`,
a type byte (a command from the host, a reply or a record from the board), the
payload length 0..255, the payload, and the CRC-16/CCITT-FALSE
(:data:`CRC`: polynomial 0x1021, initial value 0xFFFF, no reflection, no final
XOR) of ``TYPE LEN PAYLOAD``, most significant byte first.
"""

import enum

from amaranth.hdl import Cat, Module, Mux, Signal, unsigned
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.crc import catalog
from amaranth.lib.wiring import In, Out

#: The first byte of every frame.
SYNC = 0xA5
#: The frame check sequence.
CRC = catalog.CRC16_CCITT_FALSE
#: Longest payload (the length is one byte).
MAX_PAYLOAD = 255


class Error(enum.IntEnum):
    """The error codes of an ERROR reply (docs/uart.md, "Errors")."""

    CRC = 1        #: the frame's CRC is wrong
    TIMEOUT = 2    #: the frame stopped before its end (no byte for the frame time-out)
    JUNK = 3       #: bytes outside a frame (no SYNC), reported once the line is quiet
    LINE = 4       #: a character was lost on the line (stop bit 0, or overrun)
    UNKNOWN = 5    #: unknown command
    LENGTH = 6     #: wrong payload length for the command
    BUSY = 7       #: the accelerator is running: no write, configuration or start
    VALUE = 8      #: a field out of range (address, word, run configuration, credit)
    STATE = 9      #: START before any CONFIG


#: What the receiver hands on: the frame's type and length, and an error code (0: a good frame).
EVENT_LAYOUT = data.StructLayout({"cmd": unsigned(8), "length": unsigned(8), "error": unsigned(4)})
#: What the sender is asked to send: a frame's type and length (the payload is read through ``index``/``byte``).
FRAME_LAYOUT = data.StructLayout({"type": unsigned(8), "length": unsigned(8)})


class FrameReceiver(wiring.Component):
    """Finds frames in the received bytes, stores the payload, checks the CRC and the time-out.

    Parameters
    ----------
    timeout : int
        The frame time-out in clock cycles (>= 1): a frame whose next byte
        does not come within the time-out of the previous one is abandoned
        (error TIMEOUT); bytes outside a frame are reported (error JUNK, or
        LINE if a character was lost on the line) once no byte has come for
        the time-out. The time-out is :class:`QuietTimer`'s, ``timeout`` or
        up to 1/256 more (attribute ``timeout``: the cycles it is).

    Members
    -------
    rx : ``In(stream.Signature(8))``
        Received bytes (from :class:`gateware.link.uart.UARTRx`); each is taken in
        its second cycle of ``valid`` (its comparisons are registered first),
        except while ``event`` is full.
    rx_error : ``In(1)``
        A character was lost on the line (the UART's ``error`` pulse). A
        frame being received is abandoned, and its rest is skipped as junk.
    event : ``Out(stream.Signature(EVENT_LAYOUT))``
        One per frame or error: ``cmd``, ``length`` and ``error`` = 0 for a
        frame whose CRC is right (its payload is in the buffer), else an
        :class:`Error` code (``cmd`` and ``length`` as far as received). It
        stays valid until taken; meanwhile no byte is taken, so the payload
        buffer is stable until ``ready``.
    buf : ``Out(memory.ReadPort.Signature(addr_width=8, shape=8))``
        Synchronous read port of the payload buffer (block RAM on an FPGA):
        ``data`` is byte ``addr`` of the payload one cycle after ``addr``
        (with ``en``).

    Timing: a good frame's event is valid 3 cycles after its last CRC byte is
    taken; a time-out's event 2 cycles after the timer's ``quiet`` rises.
    """

    def __init__(self, timeout):
        self.asked_timeout = timeout
        self.timeout = QuietTimer.plan(timeout)[2]
        super().__init__({
            "rx": In(stream.Signature(8)), "rx_error": In(1),
            "event": Out(stream.Signature(EVENT_LAYOUT)),
            "buf": Out(memory.ReadPort.Signature(addr_width=8, shape=8)),
        })

    def elaborate(self, platform):
        m = Module()
        r = _ReceiverLogic(self, m)
        r.payload_buffer()
        r.frame_registers()
        r.quiet_timer()
        r.event_taken()
        r.crc_feed()
        r.forget_header()
        with m.FSM() as fsm:
            r.frame_states()
        r.junk_flags(fsm)
        return m


class _ReceiverLogic:
    """FrameReceiver's logic as it is built into the module ``m``: one method a part, the nets as attributes."""

    def __init__(self, receiver, m):
        self.rcv, self.m = receiver, m
        self.ev = receiver.event
        self.byte = receiver.rx.payload

    def payload_buffer(self):
        """The payload buffer (a block RAM), read through ``buf``; its write port ``wr`` is DATA's."""
        m, buf = self.m, self.rcv.buf
        m.submodules.mem = mem = memory.Memory(shape=8, depth=MAX_PAYLOAD + 1, init=[])
        self.wr = mem.write_port()
        rd = mem.read_port()
        m.d.comb += [rd.addr.eq(buf.addr), rd.en.eq(buf.en), buf.data.eq(rd.data)]

    def frame_registers(self):
        """The byte taken and its comparisons, the TYPE and LEN shown on ``event``, the payload's count."""
        m, rx, ev, byte, wr = self.m, self.rcv.rx, self.ev, self.byte, self.wr
        got = self.got = Signal()   # a byte is taken this cycle
        # A byte is taken from its second cycle on, when these registers describe it.
        seen = Signal()
        self.is_sync, self.is_zero, self.is_one = Signal(), Signal(), Signal()
        m.d.sync += [seen.eq(rx.valid & ~got),
                     self.is_sync.eq(byte == SYNC), self.is_zero.eq(byte == 0), self.is_one.eq(byte == 1)]
        # The type and length bytes, each written in its state only; the event shows 0 for one
        # not received (yet) in this frame.
        cmd_rx, len_rx = Signal(8), Signal(8)
        have_cmd, have_len = Signal(), Signal()
        self.cmd_rx, self.len_rx, self.have_cmd, self.have_len = cmd_rx, len_rx, have_cmd, have_len
        m.d.comb += [ev.payload.cmd.eq(cmd_rx & have_cmd.replicate(8)),
                     ev.payload.length.eq(len_rx & have_len.replicate(8))]
        count = self.count = Signal(8)   # payload bytes received
        self.left = Signal(8)            # payload bytes still to come
        self.last = Signal()             # the next payload byte is the last (left == 1)
        m.d.comb += [
            rx.ready.eq(~ev.valid & seen),
            got.eq(rx.valid & rx.ready),
            wr.addr.eq(count),
            wr.data.eq(byte),
        ]

    def quiet_timer(self):
        """The frame time-out: a QuietTimer restarted by each byte taken or character lost; the junk flags."""
        m = self.m
        m.submodules.timer = timer = QuietTimer(self.rcv.asked_timeout)
        self.quiet = timer.quiet
        self.junk = Signal()   # bytes outside a frame since the last event
        self.lost = Signal()   # ... and a character among them was lost on the line
        m.d.comb += timer.restart.eq(self.got | self.rcv.rx_error)

    def event_taken(self):
        """``event.valid`` cleared when the event is taken (:meth:`emit` sets it)."""
        with self.m.If(self.ev.ready):
            self.m.d.sync += self.ev.valid.eq(0)

    def crc_feed(self):
        """The CRC register's inputs, registered: it takes each byte a cycle after the byte is taken."""
        self.m.submodules.crc = crc = self.crc = CRC(data_width=8).create()
        self.crc_start, self.crc_valid = Signal(), Signal()
        self.m.d.sync += [crc.start.eq(self.crc_start), crc.valid.eq(self.crc_valid), crc.data.eq(self.byte)]

    def forget_header(self):
        """The TYPE and LEN shown by ``event`` forgotten when it is taken (or the frame is abandoned)."""
        # Not at the next SYNC, which may come while an event is out.
        with self.m.If(self.ev.ready):
            self.m.d.sync += [self.have_cmd.eq(0), self.have_len.eq(0)]

    def emit(self, error):
        """Offer the event, with ``error`` (0: a good frame)."""
        self.m.d.sync += [self.ev.valid.eq(1), self.ev.payload.error.eq(error)]

    def hunt(self):
        """A byte outside a frame: a SYNC starts one (anything else is junk, :meth:`junk_flags`)."""
        m = self.m
        with m.If(self.got & self.is_sync):
            m.d.comb += self.crc_start.eq(1)
            m.next = "CMD"

    def frame_states(self):
        """The states: HUNT for a SYNC, a frame's bytes (CMD .. CRC_LO), and the event's (JUNK_OUT .. CHECK)."""
        # A byte can come in any state but CRC_WAIT and CHECK (the UART needs 10 bit times for the
        # next, these are the 2 cycles after a CRC byte was taken).
        m, hunt, emit = self.m, self.hunt, self.emit
        with m.State("HUNT"):
            with m.If(self.junk & self.quiet & ~self.ev.valid & ~self.got & ~self.rcv.rx_error):
                m.next = "JUNK_OUT"
            hunt()
        for state in ("CMD", "LEN", "DATA", "CRC_HI", "CRC_LO"):
            self.frame_byte_state(state)
        with m.State("JUNK_OUT"):
            emit(Mux(self.lost, Error.LINE, Error.JUNK))
            m.next = "HUNT"
            hunt()
        with m.State("TIMED_OUT"):
            emit(Error.TIMEOUT)
            m.next = "HUNT"
            hunt()
        with m.State("CRC_WAIT"):        # the last CRC byte is in the CRC's input registers
            m.next = "CHECK"
        with m.State("CHECK"):           # the CRC register has taken the last CRC byte
            emit(Mux(self.crc.match_detected, 0, Error.CRC))
            m.next = "HUNT"

    def frame_byte_state(self, state):
        """State ``state`` (CMD, LEN, DATA, CRC_HI or CRC_LO): its byte taken, or a lost character or the time-out."""
        m, byte = self.m, self.byte
        count, left, last = self.count, self.left, self.last
        with m.State(state):
            with m.If(self.rcv.rx_error):    # the rest of this frame is junk now
                m.d.sync += [self.have_cmd.eq(0), self.have_len.eq(0)]
                m.next = "HUNT"
            with m.Elif(self.got):
                m.d.comb += self.crc_valid.eq(1)
                if state == "CMD":
                    m.d.sync += [self.cmd_rx.eq(byte), self.have_cmd.eq(1)]
                    m.next = "LEN"
                elif state == "LEN":
                    m.d.sync += [self.len_rx.eq(byte), self.have_len.eq(1), count.eq(0), left.eq(byte),
                                 last.eq(self.is_one)]
                    with m.If(self.is_zero):
                        m.next = "CRC_HI"
                    with m.Else():
                        m.next = "DATA"
                elif state == "DATA":
                    m.d.comb += self.wr.en.eq(1)
                    m.d.sync += [count.eq(count + 1), left.eq(left - 1), last.eq(left == 2)]
                    with m.If(last):
                        m.next = "CRC_HI"
                elif state == "CRC_HI":
                    m.next = "CRC_LO"
                else:
                    m.next = "CRC_WAIT"
            with m.Elif(self.quiet):
                m.next = "TIMED_OUT"

    def junk_flags(self, fsm):
        """``junk`` and ``lost``: set by a lost character or a byte outside a frame, cleared by JUNK_OUT."""
        # junk and lost, each set and cleared by one simple rule: a lost character anywhere
        # makes both (it abandons a frame being received); a byte outside a frame that is no
        # SYNC makes junk; JUNK_OUT reports them and clears them.
        m, junk, lost, rx_error = self.m, self.junk, self.lost, self.rcv.rx_error
        hunting = fsm.ongoing("HUNT") | fsm.ongoing("JUNK_OUT") | fsm.ongoing("TIMED_OUT")
        with m.If(rx_error | (self.got & ~self.is_sync & hunting)):
            m.d.sync += junk.eq(1)
        with m.Elif(fsm.ongoing("JUNK_OUT")):
            m.d.sync += junk.eq(0)
        with m.If(rx_error):
            m.d.sync += lost.eq(1)
        with m.Elif(fsm.ongoing("JUNK_OUT")):
            m.d.sync += lost.eq(0)


class QuietTimer(wiring.Component):
    """How long the line has been quiet: ``quiet`` rises ``timeout`` cycles after the last ``restart``.

    Parameters
    ----------
    timeout : int
        Clock cycles (>= 1). The timer counts ticks of ``P = 2**k`` cycles, the
        smallest power of two that keeps the tick count at most 256, so that
        no carry chain is longer than max(k, 8) bits; the time-out it makes,
        attribute ``timeout``, is ``N P + 1`` cycles (``N P`` when ``P`` is 1)
        with ``N = ceil(timeout / P)``: exactly ``timeout`` up to 256 cycles,
        at most ``P`` (1/256) more above.

    Members
    -------
    restart : ``In(1)``
        Start again from 0 (a byte was received).
    quiet : ``Out(1)``
        A register: 1 from ``timeout`` cycles after the cycle after the last ``restart`` (and from reset).

    Timing: ``restart`` in cycle 0 makes ``quiet`` 0 from cycle 1 to cycle
    ``timeout`` and 1 from cycle ``timeout + 1`` (until the next ``restart``).
    The prescaler's carry is registered (``tick``), and so is ``quiet``
    (set at the N-th tick): both counters count up from a synchronous reset
    to 0, so no path has more than one short carry chain or an 8-input AND.
    """

    #: Largest tick count: the tick counter is 8 bits.
    MAX_TICKS = 256

    @classmethod
    def plan(cls, timeout):
        """``(k, N, cycles)``: prescaler bits, ticks, and the time-out they make, for ``timeout`` cycles."""
        if not isinstance(timeout, int) or timeout < 1:
            raise ValueError(f"frame timeout {timeout!r}: expected clock cycles >= 1")
        k = 0
        while -(-timeout // (1 << k)) > cls.MAX_TICKS:
            k += 1
        n = -(-timeout // (1 << k))
        return k, n, (n << k) + (1 if k else 0)

    def __init__(self, timeout):
        self.k, self.n, self.timeout = self.plan(timeout)
        super().__init__({"restart": In(1), "quiet": Out(1, init=1)})

    def elaborate(self, platform):
        m = Module()
        count = Signal(range(self.n))               # ticks since the restart (while not quiet)
        quiet = Signal(init=1)
        m.d.comb += self.quiet.eq(quiet)
        if self.k:
            pre = Signal(self.k)
            tick = Signal()                          # pre wrapped round at the last edge
            with m.If(self.restart):
                m.d.sync += [pre.eq(0), tick.eq(0)]
            with m.Else():
                m.d.sync += Cat(pre, tick).eq(pre + 1)
        else:
            tick = 1
        with m.If(self.restart):
            m.d.sync += [count.eq(0), quiet.eq(0)]
        with m.Elif(tick & ~quiet):
            m.d.sync += [count.eq(count + 1), quiet.eq(count == self.n - 1)]
        return m

class FrameSender(wiring.Component):
    """Sends one frame: ``SYNC TYPE LEN PAYLOAD CRC_HI CRC_LO``.

    Members
    -------
    frame : ``In(stream.Signature(FRAME_LAYOUT))``
        The frame to send: ``type`` and ``length``. Its source must hold
        ``valid``, the payload and the bytes it shows on ``byte`` until the
        transfer, which happens in the cycle after the last CRC byte is taken
        by ``tx``: ``ready`` (a state of the sender, no logic) marks the end of
        the frame, not its start.
    index : ``Out(8)``
        The payload byte wanted (0 .. length - 1), a register.
    byte : ``In(8)``
        Payload byte ``index``, from the source; it is read 2 cycles after
        ``index`` changes (so it may be a register of ``index``, or a shift
        register shifted on ``advance``).
    advance : ``Out(1)``
        A pulse (a state, no logic) in the cycle after a payload byte other
        than the last was taken, ``index`` having moved on: a source that shifts
        its bytes out shifts then.
    tx : ``Out(stream.Signature(8))``
        The frame's bytes, to :class:`gateware.link.uart.UARTTx`; ``payload`` and ``valid`` are registers.

    Timing: each byte is chosen into the output register in one cycle (from
    ``type``, ``length``, ``byte`` or the CRC register) and offered on ``tx``
    from the next; 3 cycles after the previous byte was taken (the payload
    bytes: ``index`` moves on when a byte is taken, ``byte`` is read 2 cycles
    later). With :class:`gateware.link.uart.UARTTx`, which takes a byte while the
    previous one is on the line, a frame of ``length`` payload bytes is
    ``length + 5`` characters with no gap between them. The CRC register takes
    each byte from the output register as it is sent.
    """

    def __init__(self):
        super().__init__({
            "frame": In(stream.Signature(FRAME_LAYOUT)),
            "index": Out(8), "byte": In(8), "advance": Out(1),
            "tx": Out(stream.Signature(8)),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.crc = crc = CRC(data_width=8).create()
        tx = self.tx
        sent = Signal()
        last = Signal()                   # the byte in the output register is the last payload byte
        m.d.comb += [sent.eq(tx.valid & tx.ready), crc.data.eq(tx.payload)]
        with m.FSM():
            self._header_states(m, crc, sent)
            self._payload_states(m, crc, sent, last)
            self._crc_states(m, crc, sent)
        return m

    def _load(self, m, value):
        """``value`` into the output register, offered from the next cycle (``tx.valid`` is set with it)."""
        m.d.sync += [self.tx.payload.eq(value), self.tx.valid.eq(1)]

    def _choose(self, m, state, value, then):
        """State ``state``: ``value`` chosen into the output register, then state ``then``."""
        with m.State(state):
            self._load(m, value)
            m.next = then

    def _offer(self, m, crc, sent, state, then, checked=True):
        """State ``state``: the byte offered until taken (into the CRC if ``checked``), then ``then()``."""
        with m.State(state):
            m.d.comb += crc.valid.eq(sent & checked)
            with m.If(sent):
                m.d.sync += self.tx.valid.eq(0)
                then()

    def _header_states(self, m, crc, sent):
        """IDLE, then SYNC, TYPE and LEN, each chosen (C_...) and offered; the CRC starts at TYPE."""
        length = self.frame.payload.length
        with m.State("IDLE"):
            with m.If(self.frame.valid):
                m.d.sync += self.index.eq(0)
                self._load(m, SYNC)
                m.d.comb += crc.start.eq(1)
                m.next = "SYNC"
        self._offer(m, crc, sent, "SYNC", _goto(m, "C_TYPE"), checked=False)
        self._choose(m, "C_TYPE", self.frame.payload.type, "TYPE")
        self._offer(m, crc, sent, "TYPE", _goto(m, "C_LEN"))
        self._choose(m, "C_LEN", length, "LEN")

        def after_len():
            with m.If(length == 0):
                m.next = "C_CRC_HI"
            with m.Else():
                m.next = "C_DATA"
        self._offer(m, crc, sent, "LEN", after_len)

    def _payload_states(self, m, crc, sent, last):
        """C_DATA, DATA and WAIT, once per payload byte: ``byte`` chosen, offered, ``index`` moved on."""
        length, index = self.frame.payload.length, self.index
        with m.State("C_DATA"):           # byte is byte[index] from this cycle on
            self._load(m, self.byte)
            m.d.sync += last.eq(index + 1 == length)
            m.next = "DATA"

        def after_data():
            m.d.sync += index.eq(index + 1)
            with m.If(last):
                m.next = "C_CRC_HI"
            with m.Else():
                m.next = "WAIT"
        self._offer(m, crc, sent, "DATA", after_data)
        with m.State("WAIT"):             # index has moved on; byte follows it next cycle
            m.d.comb += self.advance.eq(1)
            m.next = "C_DATA"

    def _crc_states(self, m, crc, sent):
        """CRC_HI and CRC_LO, each chosen and offered, then DONE: the frame's transfer (``frame.ready``)."""
        self._choose(m, "C_CRC_HI", crc.crc[8:], "CRC_HI")   # the CRC register has taken the last byte
        self._offer(m, crc, sent, "CRC_HI", _goto(m, "C_CRC_LO"), checked=False)
        self._choose(m, "C_CRC_LO", crc.crc[:8], "CRC_LO")
        self._offer(m, crc, sent, "CRC_LO", _goto(m, "DONE"), checked=False)
        with m.State("DONE"):
            m.d.comb += self.frame.ready.eq(1)
            m.next = "IDLE"


def _goto(m, name):
    """A ``then`` for :meth:`FrameSender._offer`: go to state ``name``."""
    return lambda: setattr(m, "next", name)
