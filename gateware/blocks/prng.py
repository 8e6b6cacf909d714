"""The xorshift32 pseudo-random number generator (docs/spec.md section 7)."""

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
    """xorshift32, one draw ahead.

    The generator of docs/spec.md section 7 advances exactly once per step taken, before the
    step, and the step uses the new state ``r``. Here the register already
    holds that ``r``: ``load`` (at ``start``) stores ``xorshift32(seed)``, the
    draw of the run's first step, and ``advance`` (set in the cycle a step is
    taken) stores ``xorshift32(state)``, the draw of the next one. The
    xorshift logic thus sits between two registers, off the step's
    combinational path. The sequence of draws is that of docs/spec.md section 7: xorshift32(seed),
    xorshift32(xorshift32(seed)), ... It is never reseeded inside a run.
    xorshift32 is a bijection that keeps 0 fixed, so the state is never 0
    given a non-zero seed (a seed of 0 gives 0 forever; the accelerator's
    callers refuse it, see :meth:`qaccel.runconfig.RunConfig.make`).

    Members
    -------
    seed : ``In(32)``
        The run's seed, used by ``load``.
    load : ``In(1)``
        ``state <= xorshift32(seed)`` at the clock edge; wins over ``advance``.
    advance : ``In(1)``
        ``state <= xorshift32(state)`` at the clock edge.
    state : ``Out(32)``
        The register (reset value 1).
    next : ``Out(32)``
        The draw ``r`` of the current step: equal to ``state`` (a register output).
    """

    def __init__(self):
        super().__init__({
            "seed": In(32), "load": In(1), "advance": In(1),
            "state": Out(32, init=1), "next": Out(32),
        })

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.next.eq(self.state)
        with m.If(self.load):
            m.d.sync += self.state.eq(xorshift32_expr(self.seed))
        with m.Elif(self.advance):
            m.d.sync += self.state.eq(xorshift32_expr(self.state))
        return m
