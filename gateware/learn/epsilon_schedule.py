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
    """

    def __init__(self):
        super().__init__({
            "e0": In(FRACTION_BITS), "e_min": In(FRACTION_BITS), "decay_q": In(FRACTION_BITS),
            "load": In(1), "decay": In(1), "e": Out(FRACTION_BITS), "e_next": Out(FRACTION_BITS),
        })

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

        # one multiplier: the value being loaded, or the threshold the next episode will take
        nxt = decayed(Mux(self.load, self.e0, e_next), "decayed")
        with m.If(self.load):
            m.d.sync += [self.e.eq(self.e0), e_next.eq(nxt)]
        with m.Elif(self.decay):
            m.d.sync += [self.e.eq(e_next), e_next.eq(nxt)]
        return m
