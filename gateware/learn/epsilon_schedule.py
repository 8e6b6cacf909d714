"""The epsilon schedule of on-chip learning (docs/spec.md section 9.2 step 6)."""

from amaranth.hdl import Module, Mux, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.learnconfig import FRACTION_BITS


class EpsilonSchedule(wiring.Component):
    """The exploration threshold of the running episode, decayed after each episode.

    ``e`` is a register: ``load`` sets it to ``e0``; ``decay`` (set in the
    cycle an episode ends) sets it to max(e_min, (e * decay_q) >> 16). The
    next value is precomputed in a second register (``e_next``, always the
    decayed ``e``), so the multiplier sits between two registers and off the
    step's path; an episode of one step still sees its own threshold.

    Parameters
    ----------
    two_cycle : bool
        False (default): as above. True: the product ``(e * decay_q) >> 16`` is a register,
        recomputed every cycle from ``e``, and ``e_next`` = max(e_min, product) is combinational; it
        is the decayed ``e`` once ``e`` has been steady for a cycle (``ready``), so two ``decay`` pulses
        must be at least two cycles apart (and the first comes at least two cycles after ``load``).
        The multiplier then sits between registers alone (``e_min`` and ``decay_q`` must be steady
        from the cycle after ``load``).

    Members
    -------
    e0, e_min, decay_q : ``In(16)``
        Start threshold, floor and 16-bit decay fraction; sampled at ``load``
        (``e_min``, ``decay_q`` also at every ``decay``: keep them steady).
    load : ``In(1)``
        Start of a run: ``e`` = e0 after the clock edge. Wins over ``decay``.
    decay : ``In(1)``
        An episode ends: ``e`` takes the decayed value after the edge.
    e : ``Out(16)``
        The threshold of the running episode.
    e_next : ``Out(16)``
        The precomputed threshold of the next episode (the second register),
        exposed for verification.
    ready : ``Out(1)``, only with ``two_cycle``
        ``e_next`` is the decayed ``e``: no ``load`` or ``decay`` in the previous cycle.
    """

    def __init__(self, two_cycle=False):
        self.two_cycle = bool(two_cycle)
        members = {
            "e0": In(FRACTION_BITS), "e_min": In(FRACTION_BITS), "decay_q": In(FRACTION_BITS),
            "load": In(1), "decay": In(1), "e": Out(FRACTION_BITS), "e_next": Out(FRACTION_BITS),
        }
        if self.two_cycle:
            members["ready"] = Out(1)
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        e_next = self.e_next

        def decayed(x, name):
            """max(e_min, (x * decay_q) >> 16) as a signal."""
            prod = Signal(FRACTION_BITS, name=f"{name}_prod")
            out = Signal(FRACTION_BITS, name=name)
            m.d.comb += [prod.eq((x * self.decay_q) >> FRACTION_BITS),
                         out.eq(Mux(prod < self.e_min, self.e_min, prod))]
            return out

        if self.two_cycle:
            prod = Signal(FRACTION_BITS, name="prod")
            changed = Signal()           # e changed at the last edge: prod is not yet its product
            m.d.sync += [prod.eq((self.e * self.decay_q) >> FRACTION_BITS), changed.eq(self.load | self.decay)]
            m.d.comb += [e_next.eq(Mux(prod < self.e_min, self.e_min, prod)), self.ready.eq(~changed)]
            with m.If(self.load):
                m.d.sync += self.e.eq(self.e0)
            with m.Elif(self.decay):
                m.d.sync += self.e.eq(e_next)
            return m
        # one multiplier: the value being loaded, or the threshold the next episode will take
        nxt = decayed(Mux(self.load, self.e0, e_next), "decayed")
        with m.If(self.load):
            m.d.sync += [self.e.eq(self.e0), e_next.eq(nxt)]
        with m.Elif(self.decay):
            m.d.sync += [self.e.eq(e_next), e_next.eq(nxt)]
        return m
