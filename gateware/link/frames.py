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
        m.submodules.mem = mem = memory.Memory(shape=8, depth=MAX_PAYLOAD + 1, init=[])
        wr = mem.write_port()
        rd = mem.read_port()
        m.d.comb += [rd.addr.eq(self.buf.addr), rd.en.eq(self.buf.en), self.buf.data.eq(rd.data)]
        m.submodules.crc = crc = CRC(data_width=8).create()

        ev = self.event
        byte = self.rx.payload
        got = Signal()                   # a byte is taken this cycle
        # A byte is taken from its second cycle on, when these registers describe it.
        seen = Signal()
        is_sync, is_zero, is_one = Signal(), Signal(), Signal()
        m.d.sync += [seen.eq(self.rx.valid & ~got),
                     is_sync.eq(byte == SYNC), is_zero.eq(byte == 0), is_one.eq(byte == 1)]
        # The type and length bytes, each written in its state only; the event shows 0 for one
        # not received (yet) in this frame.
        cmd_rx, len_rx = Signal(8), Signal(8)
        have_cmd, have_len = Signal(), Signal()
        m.d.comb += [ev.payload.cmd.eq(cmd_rx & have_cmd.replicate(8)),
                     ev.payload.length.eq(len_rx & have_len.replicate(8))]
        count = Signal(8)                # payload bytes received
        left = Signal(8)                 # payload bytes still to come
        last = Signal()                  # the next payload byte is the last (left == 1)
        m.d.comb += [
            self.rx.ready.eq(~ev.valid & seen),
            got.eq(self.rx.valid & self.rx.ready),
            wr.addr.eq(count),
            wr.data.eq(byte),
        ]
        m.submodules.timer = timer = QuietTimer(self.asked_timeout)
        quiet = timer.quiet
        junk = Signal()                  # bytes outside a frame since the last event
        lost = Signal()                  # ... and a character among them was lost on the line
        m.d.comb += timer.restart.eq(got | self.rx_error)
        with m.If(ev.ready):
            m.d.sync += ev.valid.eq(0)

        def emit(error):
            m.d.sync += [ev.valid.eq(1), ev.payload.error.eq(error)]

        # the CRC register takes each byte a cycle after it is taken, from registers
        crc_start, crc_valid = Signal(), Signal()
        m.d.sync += [crc.start.eq(crc_start), crc.valid.eq(crc_valid), crc.data.eq(byte)]
        # The type and length shown by the event are forgotten when the event is taken (or the
        # frame is abandoned), not at the next SYNC, which may come while an event is out.
        with m.If(ev.ready):
            m.d.sync += [have_cmd.eq(0), have_len.eq(0)]

        def hunt():
            """A byte outside a frame: a SYNC starts one (anything else is junk, below)."""
            with m.If(got & is_sync):
                m.d.comb += crc_start.eq(1)
                m.next = "CMD"

        # A byte can come in any state but CRC_WAIT and CHECK (the UART needs 10 bit times for the
        # next, these are the 2 cycles after a CRC byte was taken).
        with m.FSM() as fsm:
            with m.State("HUNT"):
                with m.If(junk & quiet & ~ev.valid & ~got & ~self.rx_error):
                    m.next = "JUNK_OUT"
                hunt()
            for state in ("CMD", "LEN", "DATA", "CRC_HI", "CRC_LO"):
                with m.State(state):
                    with m.If(self.rx_error):    # the rest of this frame is junk now
                        m.d.sync += [have_cmd.eq(0), have_len.eq(0)]
                        m.next = "HUNT"
                    with m.Elif(got):
                        m.d.comb += crc_valid.eq(1)
                        if state == "CMD":
                            m.d.sync += [cmd_rx.eq(byte), have_cmd.eq(1)]
                            m.next = "LEN"
                        elif state == "LEN":
                            m.d.sync += [len_rx.eq(byte), have_len.eq(1), count.eq(0), left.eq(byte), last.eq(is_one)]
                            with m.If(is_zero):
                                m.next = "CRC_HI"
                            with m.Else():
                                m.next = "DATA"
                        elif state == "DATA":
                            m.d.comb += wr.en.eq(1)
                            m.d.sync += [count.eq(count + 1), left.eq(left - 1), last.eq(left == 2)]
                            with m.If(last):
                                m.next = "CRC_HI"
                        elif state == "CRC_HI":
                            m.next = "CRC_LO"
                        else:
                            m.next = "CRC_WAIT"
                    with m.Elif(quiet):
                        m.next = "TIMED_OUT"
            with m.State("JUNK_OUT"):
                emit(Mux(lost, Error.LINE, Error.JUNK))
                m.next = "HUNT"
                hunt()
            with m.State("TIMED_OUT"):
                emit(Error.TIMEOUT)
                m.next = "HUNT"
                hunt()
            with m.State("CRC_WAIT"):        # the last CRC byte is in the CRC's input registers
                m.next = "CHECK"
            with m.State("CHECK"):           # the CRC register has taken the last CRC byte
                emit(Mux(crc.match_detected, 0, Error.CRC))
                m.next = "HUNT"
        # junk and lost, each set and cleared by one simple rule: a lost character anywhere
        # makes both (it abandons a frame being received); a byte outside a frame that is no
        # SYNC makes junk; JUNK_OUT reports them and clears them.
        hunting = fsm.ongoing("HUNT") | fsm.ongoing("JUNK_OUT") | fsm.ongoing("TIMED_OUT")
        with m.If(self.rx_error | (got & ~is_sync & hunting)):
            m.d.sync += junk.eq(1)
        with m.Elif(fsm.ongoing("JUNK_OUT")):
            m.d.sync += junk.eq(0)
        with m.If(self.rx_error):
            m.d.sync += lost.eq(1)
        with m.Elif(fsm.ongoing("JUNK_OUT")):
            m.d.sync += lost.eq(0)
        return m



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
        length = self.frame.payload.length
        index = self.index
        sent = Signal()
        last = Signal()                   # the byte in the output register is the last payload byte
        m.d.comb += [sent.eq(tx.valid & tx.ready), crc.data.eq(tx.payload)]

        # tx.valid is a register: set with the byte, cleared when the byte is taken
        def load(value):
            m.d.sync += [tx.payload.eq(value), tx.valid.eq(1)]

        def choose(state, value, then):
            with m.State(state):
                load(value)
                m.next = then

        def offer(state, then, checked=True):
            with m.State(state):
                m.d.comb += crc.valid.eq(sent & checked)
                with m.If(sent):
                    m.d.sync += tx.valid.eq(0)
                    then()

        def goto(name):
            return lambda: setattr(m, "next", name)

        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.frame.valid):
                    m.d.sync += index.eq(0)
                    load(SYNC)
                    m.d.comb += crc.start.eq(1)
                    m.next = "SYNC"
            offer("SYNC", goto("C_TYPE"), checked=False)
            choose("C_TYPE", self.frame.payload.type, "TYPE")
            offer("TYPE", goto("C_LEN"))
            choose("C_LEN", length, "LEN")

            def after_len():
                with m.If(length == 0):
                    m.next = "C_CRC_HI"
                with m.Else():
                    m.next = "C_DATA"
            offer("LEN", after_len)
            with m.State("C_DATA"):           # byte is byte[index] from this cycle on
                load(self.byte)
                m.d.sync += last.eq(index + 1 == length)
                m.next = "DATA"

            def after_data():
                m.d.sync += index.eq(index + 1)
                with m.If(last):
                    m.next = "C_CRC_HI"
                with m.Else():
                    m.next = "WAIT"
            offer("DATA", after_data)
            with m.State("WAIT"):             # index has moved on; byte follows it next cycle
                m.d.comb += self.advance.eq(1)
                m.next = "C_DATA"
            choose("C_CRC_HI", crc.crc[8:], "CRC_HI")   # the CRC register has taken the last byte
            offer("CRC_HI", goto("C_CRC_LO"), checked=False)
            choose("C_CRC_LO", crc.crc[:8], "CRC_LO")
            offer("CRC_LO", goto("DONE"), checked=False)
            with m.State("DONE"):
                m.d.comb += self.frame.ready.eq(1)
                m.next = "IDLE"
        return m
