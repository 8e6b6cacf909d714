"""The step counter and the episode counter (thesis section 3.5.1 (iii), (iv))."""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.runconfig import DEFAULT_COUNTER_BITS  # the thesis's 8 bits


class _Counter(wiring.Component):
    """An up-counter with synchronous clear.

    Parameters
    ----------
    width : int
        Counter width in bits (default 8, as in the thesis).

    Members
    -------
    clr : ``In(1)``
        Synchronous clear: ``count`` is 0 after the clock edge. Wins over ``inc``.
    inc : ``In(1)``
        Count enable: ``count`` is ``count + 1`` (mod ``2**width``) after the edge.
    count : ``Out(width)``
        The registered count (0 after reset).
    next : ``Out(width)``
        ``count + 1`` (mod ``2**width``), combinational: the value the counter
        takes if ``inc`` is set. The accelerator compares it against its limit
        so the limit needs no subtractor.
    """

    def __init__(self, width=DEFAULT_COUNTER_BITS):
        if not isinstance(width, int) or width < 1:
            raise ValueError(f"{type(self).__name__} width: expected a positive integer, got {width!r}")
        self.width = width
        super().__init__({
            "clr": In(1), "inc": In(1),
            "count": Out(width), "next": Out(width),
        })

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.next.eq(self.count + 1)
        with m.If(self.clr):
            m.d.sync += self.count.eq(0)
        with m.Elif(self.inc):
            m.d.sync += self.count.eq(self.next)
        return m


class StepCounter(_Counter):
    """Steps taken in the current episode (thesis "Step Counter").

    In the accelerator ``count`` is the number of steps already taken in the
    episode, ``next`` the step number of the step being taken; ``clr`` is the
    episode reset (end of episode or start of run). See :class:`_Counter` for
    the members; ``width`` is the accelerator's ``step_bits``.
    """


class EpisodeCounter(_Counter):
    """Episodes finished in the current run (thesis "Episode Counter").

    In the accelerator ``count`` is the index of the running episode (the
    ``episode`` field of its record); ``inc`` is set when an episode ends and
    ``clr`` by an accepted ``start``. See :class:`_Counter` for the members;
    ``width`` is the accelerator's ``episode_bits``.
    """
