"""A UART receiver and transmitter (8 data bits, no parity, 1 stop bit: "8N1"), least significant bit first.

These are the board's serial link to the host (docs/uart.md); one bit lasts ``divisor``
clock cycles, so the baud rate is ``clk_hz / divisor``. The line idles high; a
character is a start bit (0), the 8 data bits, bit 0 first, and a stop bit (1).
"""

from amaranth.hdl import Cat, Module, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.cdc import FFSynchronizer
from amaranth.lib.wiring import In, Out


def check_divisor(divisor):
    if not isinstance(divisor, int) or divisor < 4:
        raise ValueError(f"UART divisor {divisor!r}: expected an integer >= 4 (clock cycles per bit)")


class UARTRx(wiring.Component):
    """Receives 8N1 characters from the ``rx`` pin.

    Parameters
    ----------
    divisor : int
        Clock cycles per bit, >= 4.

    Members
    -------
    rx : ``In(1)``
        The serial line (asynchronous: it passes a two-flip-flop synchroniser
        first, which adds 2 cycles of latency). Idles high.
    data : ``Out(stream.Signature(8))``
        One received character. ``valid`` rises about half a bit time after the
        middle of the stop bit and stays 1 until the byte is taken (``ready``).
        The receiver holds one byte: a character completed while the previous
        one has not been taken is dropped and flagged on ``error``.
    error : ``Out(1)``
        A one-cycle pulse when a character is lost: its stop bit was 0
        (a framing error: noise, a baud-rate mismatch or a break) or it
        arrived while ``data`` was still full (an overrun).

    Timing: the falling edge of the start bit is seen after the synchroniser;
    the line is then sampled every ``divisor`` cycles, starting
    ``divisor // 2`` cycles after the edge (the middle of the start bit; a
    start bit that is 1 again there is taken for a glitch and ignored). The
    stop bit is sampled in its middle; the receiver is ready for the next start
    bit from that cycle on, so back-to-back characters are received.
    """

    def __init__(self, divisor):
        check_divisor(divisor)
        self.divisor = divisor
        super().__init__({"rx": In(1, init=1), "data": Out(stream.Signature(8)), "error": Out(1)})

    def elaborate(self, platform):
        m = Module()
        rx = Signal(init=1)
        m.submodules.sync_rx = FFSynchronizer(self.rx, rx, init=1)
        timer = Signal(range(self.divisor))
        bit = Signal(range(10))          # 0 start, 1..8 data, 9 stop
        shreg = Signal(8)
        with m.If(self.data.ready):
            m.d.sync += self.data.valid.eq(0)
        m.d.sync += self.error.eq(0)
        with m.FSM():
            with m.State("IDLE"):
                with m.If(~rx):
                    m.d.sync += [timer.eq(self.divisor // 2 - 1), bit.eq(0)]
                    m.next = "BITS"
            with m.State("BITS"):
                with m.If(timer != 0):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.sync += [timer.eq(self.divisor - 1), bit.eq(bit + 1)]
                    with m.If(bit == 0):
                        with m.If(rx):           # the start bit did not last: a glitch
                            m.next = "IDLE"
                    with m.Elif(bit <= 8):
                        m.d.sync += shreg.eq(Cat(shreg[1:], rx))
                    with m.Else():               # the middle of the stop bit
                        m.next = "IDLE"
                        with m.If(~rx | (self.data.valid & ~self.data.ready)):
                            m.d.sync += self.error.eq(1)
                        with m.Else():
                            m.d.sync += [self.data.payload.eq(shreg), self.data.valid.eq(1)]
        return m


class UARTTx(wiring.Component):
    """Sends 8N1 characters on the ``tx`` pin.

    Parameters
    ----------
    divisor : int
        Clock cycles per bit, >= 4.

    Members
    -------
    data : ``In(stream.Signature(8))``
        The character to send. It is taken (``ready`` 1) in the last cycle of
        the previous character's stop bit (or at once when idle), so
        characters offered back to back leave the pin with no gap.
    tx : ``Out(1)``
        The serial line, a register (no glitches); 1 when idle.
    busy : ``Out(1)``
        A character is on the line.

    Timing: the start bit begins in the cycle after the byte is taken and
    every bit lasts exactly ``divisor`` cycles: a character is ``10 * divisor``
    cycles long.
    """

    def __init__(self, divisor):
        check_divisor(divisor)
        self.divisor = divisor
        super().__init__({"data": In(stream.Signature(8)), "tx": Out(1, init=1), "busy": Out(1)})

    def elaborate(self, platform):
        m = Module()
        timer = Signal(range(self.divisor))
        bits = Signal(range(11))          # bits still to send, the current one included
        shreg = Signal(10, init=0x3FF)   # bit 0 is on the line
        m.d.comb += [
            self.tx.eq(shreg[0]),
            self.busy.eq(bits != 0),
            # ready in the last cycle of a stop bit too: the next start bit follows with no gap
            self.data.ready.eq((bits == 0) | ((bits == 1) & (timer == 0))),
        ]
        with m.If(self.data.valid & self.data.ready):
            m.d.sync += [
                shreg.eq(Cat(0, self.data.payload, 1)),
                bits.eq(10),
                timer.eq(self.divisor - 1),
            ]
        with m.Elif(bits != 0):
            with m.If(timer != 0):
                m.d.sync += timer.eq(timer - 1)
            with m.Else():
                m.d.sync += [
                    timer.eq(self.divisor - 1),
                    shreg.eq(Cat(shreg[1:], 1)),
                    bits.eq(bits - 1),
                ]
        return m
