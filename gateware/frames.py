"""The frames of the host link (docs/uart.md): a receiver that checks them and a sender that builds them.

A frame is ``SYNC TYPE LEN PAYLOAD[LEN] CRC_HI CRC_LO``: the byte :data:`SYNC`,
a type byte (a command from the host, a reply or a record from the board), the
payload length 0..255, the payload, and the CRC-16/CCITT-FALSE
(:data:`CRC`: polynomial 0x1021, initial value 0xFFFF, no reflection, no final
XOR) of ``TYPE LEN PAYLOAD``, most significant byte first.
"""

import enum

from amaranth.hdl import Module, Mux, Signal, unsigned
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
        does not come within ``timeout`` cycles of the previous one is
        abandoned (error TIMEOUT); bytes outside a frame are reported (error
        JUNK, or LINE if a character was lost on the line) once no byte has
        come for ``timeout`` cycles.

    Members
    -------
    rx : ``In(stream.Signature(8))``
        Received bytes (from :class:`gateware.uart.UARTRx`); taken one per
        cycle except while ``event`` is full.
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

    Timing: a good frame's event is valid 2 cycles after its last CRC byte is
    taken; a time-out's event in the cycle after the counter runs out.
    """

    def __init__(self, timeout):
        if not isinstance(timeout, int) or timeout < 1:
            raise ValueError(f"FrameReceiver timeout {timeout!r}: expected clock cycles >= 1")
        self.timeout = timeout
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
        count = Signal(8)                # payload bytes received
        m.d.comb += [
            self.rx.ready.eq(~ev.valid),
            got.eq(self.rx.valid & self.rx.ready),
            crc.data.eq(byte),
            wr.addr.eq(count),
            wr.data.eq(byte),
        ]
        timer = Signal(range(self.timeout + 1))   # cycles left before the line counts as quiet
        quiet = Signal()
        junk = Signal()                  # bytes outside a frame since the last event
        lost = Signal()                  # ... and a character among them was lost on the line
        with m.If(got | self.rx_error):
            m.d.sync += timer.eq(self.timeout)
        with m.Elif(timer != 0):
            m.d.sync += timer.eq(timer - 1)
        m.d.comb += quiet.eq(timer == 0)
        with m.If(ev.ready):
            m.d.sync += ev.valid.eq(0)

        def emit(error):
            m.d.sync += [ev.valid.eq(1), ev.payload.error.eq(error)]

        with m.FSM():
            with m.State("HUNT"):
                with m.If(got & (byte == SYNC)):
                    m.d.comb += crc.start.eq(1)
                    m.d.sync += [ev.payload.cmd.eq(0), ev.payload.length.eq(0)]
                    m.next = "CMD"
                with m.Elif(got | self.rx_error):
                    m.d.sync += junk.eq(1)
                    with m.If(self.rx_error):
                        m.d.sync += lost.eq(1)
                with m.Elif(junk & quiet & ~ev.valid):
                    emit(Mux(lost, Error.LINE, Error.JUNK))
                    m.d.sync += [junk.eq(0), lost.eq(0), ev.payload.cmd.eq(0), ev.payload.length.eq(0)]
            for state in ("CMD", "LEN", "DATA", "CRC_HI", "CRC_LO"):
                with m.State(state):
                    with m.If(self.rx_error):    # the rest of this frame is junk now
                        m.d.sync += [junk.eq(1), lost.eq(1)]
                        m.next = "HUNT"
                    with m.Elif(got):
                        m.d.comb += crc.valid.eq(1)
                        if state == "CMD":
                            m.d.sync += ev.payload.cmd.eq(byte)
                            m.next = "LEN"
                        elif state == "LEN":
                            m.d.sync += [ev.payload.length.eq(byte), count.eq(0)]
                            with m.If(byte == 0):
                                m.next = "CRC_HI"
                            with m.Else():
                                m.next = "DATA"
                        elif state == "DATA":
                            m.d.comb += wr.en.eq(1)
                            m.d.sync += count.eq(count + 1)
                            with m.If(count + 1 == ev.payload.length):
                                m.next = "CRC_HI"
                        elif state == "CRC_HI":
                            m.next = "CRC_LO"
                        else:
                            m.next = "CHECK"
                    with m.Elif(quiet):
                        emit(Error.TIMEOUT)
                        m.next = "HUNT"
            with m.State("CHECK"):           # the CRC register has taken the last CRC byte
                emit(Mux(crc.match_detected, 0, Error.CRC))
                m.next = "HUNT"
        return m


class FrameSender(wiring.Component):
    """Sends one frame: ``SYNC TYPE LEN PAYLOAD CRC_HI CRC_LO``.

    Members
    -------
    frame : ``In(stream.Signature(FRAME_LAYOUT))``
        The frame to send: ``type`` and ``length``. Its source must hold
        ``valid``, the payload and the bytes it shows on ``byte`` until the
        transfer, which happens in the cycle the last CRC byte is taken by
        ``tx``: ``ready`` marks the end of the frame, not its start.
    index : ``Out(8)``
        The payload byte wanted now (0 .. length - 1).
    byte : ``In(8)``
        Payload byte ``index``, from the source, combinationally.
    tx : ``Out(stream.Signature(8))``
        The frame's bytes, to :class:`gateware.uart.UARTTx`.

    Timing: the SYNC byte is offered in the cycle after ``frame.valid`` is
    seen; then one byte per ``tx`` transfer, so a frame of ``length`` payload
    bytes is ``length + 5`` characters with no gap between them.
    """

    def __init__(self):
        super().__init__({
            "frame": In(stream.Signature(FRAME_LAYOUT)),
            "index": Out(8), "byte": In(8),
            "tx": Out(stream.Signature(8)),
        })

    def elaborate(self, platform):
        m = Module()
        m.submodules.crc = crc = CRC(data_width=8).create()
        tx = self.tx
        length = self.frame.payload.length
        index = self.index
        sent = Signal()
        m.d.comb += [sent.eq(tx.valid & tx.ready), crc.data.eq(tx.payload)]
        with m.FSM():
            with m.State("IDLE"):
                with m.If(self.frame.valid):
                    m.d.sync += index.eq(0)
                    m.d.comb += crc.start.eq(1)
                    m.next = "SYNC"
            with m.State("SYNC"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(SYNC)]
                with m.If(sent):
                    m.next = "TYPE"
            with m.State("TYPE"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(self.frame.payload.type), crc.valid.eq(sent)]
                with m.If(sent):
                    m.next = "LEN"
            with m.State("LEN"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(length), crc.valid.eq(sent)]
                with m.If(sent):
                    with m.If(length == 0):
                        m.next = "CRC_HI"
                    with m.Else():
                        m.next = "DATA"
            with m.State("DATA"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(self.byte), crc.valid.eq(sent)]
                with m.If(sent):
                    m.d.sync += index.eq(index + 1)
                    with m.If(index + 1 == length):
                        m.next = "CRC_HI"
            with m.State("CRC_HI"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(crc.crc[8:])]
                with m.If(sent):
                    m.next = "CRC_LO"
            with m.State("CRC_LO"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(crc.crc[:8])]
                with m.If(sent):
                    m.d.comb += self.frame.ready.eq(1)
                    m.next = "IDLE"
        return m
