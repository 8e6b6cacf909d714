"""WideCounter: a 32-bit event counter in two halves with a registered carry, for the host link's
record and cycle counts (docs/uart.md, STATUS), so that no carry chain is longer than 17 bits."""

from amaranth.hdl import Cat, Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out


class WideCounter(wiring.Component):
    """Counts ``inc`` pulses; ``restart`` sets the count to ``restart_value``.

    Parameters
    ----------
    width : int
        Bits of the count (wraps round at ``2**width``).
    restart_value : int
        The count after ``restart`` (0, or 1 to count the restart's own cycle).
    low_bits : int
        Bits of the low half (default ``width // 2``).

    Members
    -------
    inc : ``In(1)``
        Count one (in this cycle).
    restart : ``In(1)``
        Start again from ``restart_value`` (before ``inc``: a cycle with both counts only the restart).
    value : ``Out(width)``
        The count of the events up to the previous cycle, exact in every cycle.

    Timing: the low half increments in the cycle after ``inc``; its carry out is registered and
    added to the high half one cycle later, and ``value`` adds the pending carry to the high half
    (a ``width - low_bits``-bit adder on the read path only), so ``value`` is always the count.
    """

    def __init__(self, width=32, restart_value=0, low_bits=None):
        self.width, self.restart_value = width, restart_value
        self.low_bits = width // 2 if low_bits is None else low_bits
        super().__init__({"inc": In(1), "restart": In(1), "value": Out(width)})

    def elaborate(self, platform):
        m = Module()
        lo = Signal(self.low_bits)
        hi = Signal(self.width - self.low_bits)
        carry = Signal()                 # lo wrapped round at the last edge: hi is one short
        with m.If(self.restart):
            m.d.sync += [lo.eq(self.restart_value), hi.eq(0), carry.eq(0)]
        with m.Else():
            with m.If(self.inc):
                m.d.sync += Cat(lo, carry).eq(lo + 1)
            with m.Else():
                m.d.sync += carry.eq(0)
            with m.If(carry):
                m.d.sync += hi.eq(hi + 1)
        m.d.comb += self.value.eq(Cat(lo, (hi + carry)[:len(hi)]))
        return m
