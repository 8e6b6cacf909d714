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
        one has not been taken (by the cycle before) is dropped and flagged on
        ``error``.
    error : ``Out(1)``
        A one-cycle pulse when a character is lost: its stop bit was 0
        (a framing error: noise, a baud-rate mismatch or a break) or it
        arrived while ``data`` was still full (an overrun).

    Timing: the falling edge of the start bit is seen after the synchroniser;
    the line is then sampled every ``divisor`` cycles, starting
    ``divisor // 2`` cycles after the edge (the middle of the start bit; a
    start bit that is 1 again there is taken for a glitch and ignored). The
    stop bit is sampled in its middle; the receiver is ready for the next start
    bit from that cycle on, so back-to-back characters are received. The bit
    timer counts down to -1, its sign bit marking a sample.
    """

    def __init__(self, divisor):
        check_divisor(divisor)
        self.divisor = divisor
        super().__init__({"rx": In(1, init=1), "data": Out(stream.Signature(8)), "error": Out(1)})

    def elaborate(self, platform):
        m = Module()
        rx = Signal(init=1)
        m.submodules.sync_rx = FFSynchronizer(self.rx, rx, init=1)
        timer = Signal(range(-1, self.divisor - 1))   # cycles to the next sample - 1: -1 samples
        bit = Signal(range(10))          # 0 start, 1..8 data, 9 stop
        shreg = Signal(8)
        with m.If(self.data.ready):
            m.d.sync += self.data.valid.eq(0)
        m.d.sync += self.error.eq(0)
        with m.FSM():
            with m.State("IDLE"):
                with m.If(~rx):
                    m.d.sync += [timer.eq(self.divisor // 2 - 2), bit.eq(0)]
                    m.next = "BITS"
            with m.State("BITS"):
                with m.If(~timer[-1]):
                    m.d.sync += timer.eq(timer - 1)
                with m.Else():
                    m.d.sync += [timer.eq(self.divisor - 2), bit.eq(bit + 1)]
                    with m.If(bit == 0):
                        with m.If(rx):           # the start bit did not last: a glitch
                            m.next = "IDLE"
                    with m.Elif(bit <= 8):
                        m.d.sync += shreg.eq(Cat(shreg[1:], rx))
                    with m.Else():               # the middle of the stop bit
                        m.next = "IDLE"
                        with m.If(~rx | self.data.valid):   # (valid: not taken by the cycle before)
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
        The character to send. ``ready`` is a register: it is 1 while the
        one-byte holding register is empty, so a character is taken while the
        previous one is still on the line, and characters offered back to back
        leave the pin with no gap.
    tx : ``Out(1)``
        The serial line, a register (no glitches); 1 when idle.
    busy : ``Out(1)``
        A character is on the line or waiting in the holding register.

    Timing: a character taken while the line is idle starts its start bit 2
    cycles later (one cycle in the holding register); every bit lasts exactly
    ``divisor`` cycles: a character is ``10 * divisor`` cycles long. The bit
    timer counts down to -1, its sign bit ending the bit, so no path is longer
    than one short carry chain.
    """

    def __init__(self, divisor):
        check_divisor(divisor)
        self.divisor = divisor
        super().__init__({"data": In(stream.Signature(8)), "tx": Out(1, init=1), "busy": Out(1)})

    def elaborate(self, platform):
        m = Module()
        hold = Signal(8)
        full = Signal()                   # hold has a character
        timer = Signal(range(-1, self.divisor - 1), init=-1)   # cycles of this bit left - 1: -1 in its last
        shreg = Signal(10, init=0x3FF)   # bit 0 is on the line
        stop = Signal(10)                 # one-hot: bit 0 set while the stop bit is on the line
        active = Signal()                 # a character is on the line
        m.d.comb += [self.tx.eq(shreg[0]), self.busy.eq(active | full), self.data.ready.eq(~full)]
        with m.If(self.data.valid & ~full):
            m.d.sync += [hold.eq(self.data.payload), full.eq(1)]
        with m.If(~active | (timer[-1] & stop[0])):      # the line is free from the next cycle
            with m.If(full):
                m.d.sync += [shreg.eq(Cat(0, hold, 1)), stop.eq(1 << 9), timer.eq(self.divisor - 2),
                             active.eq(1), full.eq(0)]
            with m.Else():
                m.d.sync += active.eq(0)
        with m.Elif(timer[-1]):
            m.d.sync += [timer.eq(self.divisor - 2), shreg.eq(Cat(shreg[1:], 1)), stop.eq(stop >> 1)]
        with m.Else():
            m.d.sync += timer.eq(timer - 1)
        return m
