"""The xorshift32 pseudo-random number generator (SPEC section 7)."""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out


def xorshift32_expr(x):
    """The Amaranth expression of one xorshift32 step (13, 17, 5) of the 32-bit value ``x``.

    Mirrors :func:`qaccel.prng.xorshift32` bit for bit (left shifts truncated to 32 bits).
    """
    x1 = x ^ (x << 13)[:32]
    x2 = x1 ^ (x1 >> 17)
    x3 = x2 ^ (x2 << 5)[:32]
    return x3[:32]


class PRNG(wiring.Component):
    """xorshift32 state register with its next-state logic.

    The generator advances exactly once per step taken, before the step: in
    the cycle a step is taken the accelerator uses ``next`` (the SPEC's ``r``,
    the new state) and sets ``advance``, so ``state`` holds ``r`` after the
    edge. It is never reseeded inside a run; ``load`` at ``start`` loads the
    seed. xorshift32 is a bijection that keeps 0 fixed, so the state is never
    0 given a non-zero seed (a seed of 0 gives 0 forever; the accelerator's
    callers refuse it, see :meth:`qaccel.runconfig.RunConfig.make`).

    Members
    -------
    seed : ``In(32)``
        Value loaded by ``load``.
    load : ``In(1)``
        ``state <= seed`` at the clock edge; wins over ``advance``.
    advance : ``In(1)``
        ``state <= next`` at the clock edge.
    state : ``Out(32)``
        The registered state (reset value 1).
    next : ``Out(32)``
        ``xorshift32(state)``, combinational: the draw ``r`` of the current step.
    """

    def __init__(self):
        super().__init__({
            "seed": In(32), "load": In(1), "advance": In(1),
            "state": Out(32, init=1), "next": Out(32),
        })

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.next.eq(xorshift32_expr(self.state))
        with m.If(self.load):
            m.d.sync += self.state.eq(self.seed)
        with m.Elif(self.advance):
            m.d.sync += self.state.eq(self.next)
        return m
