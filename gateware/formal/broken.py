"""The deliberately broken blocks: one or more per formal property, each of which sby must refute.

Each faulty block subclasses the real one (same constructor, same signature)
and overrides ``elaborate``. The harness builds the real
:class:`~gateware.tops.thesis.QAccelerator` with the faulty block in its place through
the top's verification hook (:func:`blocks_for` returns the
:class:`~gateware.tops.thesis.Blocks` to pass). Two of the stream faults are not in a
block but in the ``ready`` wire between the consumer and the accelerator;
:class:`~gateware.formal.harness.FormalHarness` applies those itself. See
docs/formal.md, "Broken variants".
"""

from dataclasses import replace
from typing import Callable, NamedTuple, Optional

from amaranth.hdl import Module, Signal

from gateware.blocks.comparator import EqualityComparator
from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.counters import EpisodeCounter, StepCounter
from gateware.blocks.prng import PRNG
from gateware.tops.thesis import Blocks

__all__ = ["NoBumpCoordUnit", "LateComparator", "HalfRateStepCounter", "RepeatingEpisodeCounter",
           "TruncatedSeedPRNG", "RotatePRNG", "Mutation", "MUTATIONS", "DEFAULT_MUTATION",
           "mutation_name", "blocks_for"]


class NoBumpCoordUnit(CoordUnit):
    """CoordUnit whose bump output is stuck at 0: a move off the grid is taken."""

    def elaborate(self, platform):
        m = Module()
        m.submodules.genuine = cu = CoordUnit(self.rows, self.cols, self.actions.n)
        m.d.comb += [cu.a.eq(self.a), cu.b.eq(self.b), cu.action.eq(self.action),
                     self.ta.eq(cu.ta), self.tb.eq(cu.tb), self.bump.eq(0)]
        return m


class LateComparator(EqualityComparator):
    """Off-by-one comparator: ``eq = (a == b + 1)``, one count too late."""

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.eq.eq(self.a == (self.b + 1)[:self.width])
        return m


class HalfRateStepCounter(StepCounter):
    """Step counter that counts only every second ``inc``: episodes run about twice as long,
    while the count itself never passes the limit."""

    def elaborate(self, platform):
        m = Module()
        half = Signal()
        m.d.comb += self.next.eq(self.count + 1)
        with m.If(self.clr):
            m.d.sync += [self.count.eq(0), half.eq(0)]
        with m.Elif(self.inc):
            m.d.sync += half.eq(~half)
            with m.If(half):
                m.d.sync += self.count.eq(self.next)
        return m


class RepeatingEpisodeCounter(EpisodeCounter):
    """Episode counter that misses its first increment after a clear: the record of
    episode 0 is sent twice (and the run lasts one episode longer)."""

    def elaborate(self, platform):
        m = Module()
        missed = Signal()
        m.d.comb += self.next.eq(self.count + 1)
        with m.If(self.clr):
            m.d.sync += [self.count.eq(0), missed.eq(0)]
        with m.Elif(self.inc):
            m.d.sync += missed.eq(1)
            with m.If(missed):
                m.d.sync += self.count.eq(self.next)
        return m


class TruncatedSeedPRNG(PRNG):
    """PRNG whose seed bus is only 16 bits wide: a legal seed such as 0x10000 loads 0."""

    def elaborate(self, platform):
        m = Module()
        m.submodules.genuine = g = PRNG()
        m.d.comb += [g.seed.eq(self.seed[:16]), g.load.eq(self.load), g.advance.eq(self.advance),
                     self.state.eq(g.state), self.next.eq(g.next)]
        return m


def _rotating_xorshift(x):
    x1 = x ^ x.rotate_left(13)
    x2 = x1 ^ x1.rotate_right(17)
    return x2 ^ x2.rotate_left(5)


class RotatePRNG(PRNG):
    """xorshift32 written with rotations instead of shifts: not a bijection
    (0xFFFFFFFF maps to 0)."""

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.next.eq(self.state)
        with m.If(self.load):
            m.d.sync += self.state.eq(_rotating_xorshift(self.seed))
        with m.Elif(self.advance):
            m.d.sync += self.state.eq(_rotating_xorshift(self.state))
        return m


class Mutation(NamedTuple):
    """A broken variant: the property it breaks, the field of :class:`~gateware.tops.thesis.Blocks`
    it replaces with ``factory`` (both None for a fault in the harness's ready wire), and
    what goes wrong."""

    prop: str
    block: Optional[str]
    factory: Optional[Callable]
    description: str


#: Broken variants by name.
MUTATIONS = {
    "no_bump": Mutation(
        "position", "coord_unit", NoBumpCoordUnit,
        "the coordinate unit never reports a bump: a move off the grid is taken"),
    "late_step_limit": Mutation(
        "step_bound", "cmp_step_limit", LateComparator,
        "the step-limit comparator is off by one (next == max_steps + 1)"),
    "half_rate_step_counter": Mutation(
        "episode_length", "step_counter", HalfRateStepCounter,
        "the step counter counts every second step only, so an episode runs 2*max_steps - 1 "
        "steps (the counter itself stays in range)"),
    "extra_episode": Mutation(
        "record_count", "cmp_last_episode", LateComparator,
        "the last-episode comparator is off by one: one episode too many"),
    "ready_ignored": Mutation(
        "stream", None, None,
        "the accelerator sees ready stuck at 1: a record the consumer has not taken is "
        "overwritten (lost)"),
    "ready_registered": Mutation(
        "stream", None, None,
        "the accelerator sees ready one cycle late: a record is taken twice (duplicated) or "
        "overwritten"),
    "episode_repeat": Mutation(
        "stream", "episode_counter", RepeatingEpisodeCounter,
        "the episode counter misses its first increment: the record of episode 0 is sent twice"),
    "seed_truncated": Mutation(
        "prng_nonzero", "prng", TruncatedSeedPRNG,
        "the seed bus is 16 bits wide: the legal seed 0x10000 loads state 0"),
    "prng_rotate": Mutation(
        "prng_nonzero", "prng", RotatePRNG,
        "xorshift with rotations instead of shifts: 0xFFFFFFFF steps to 0"),
}

#: The broken variant ``broken=True`` means for each property.
DEFAULT_MUTATION = {
    "position": "no_bump",
    "step_bound": "late_step_limit",
    "episode_length": "half_rate_step_counter",
    "record_count": "extra_episode",
    "stream": "ready_ignored",
    "prng_nonzero": "seed_truncated",
}


def mutation_name(mutation):
    """``mutation`` if it is a key of :data:`MUTATIONS` (or None); ValueError otherwise."""
    if mutation is not None and mutation not in MUTATIONS:
        raise ValueError(f"unknown mutation {mutation!r}; expected one of {', '.join(MUTATIONS)}")
    return mutation


def blocks_for(mutation=None):
    """The :class:`~gateware.tops.thesis.Blocks` of the top for ``mutation`` (None: the real design):
    the real blocks, with the mutation's faulty block in its place."""
    mut = MUTATIONS[mutation_name(mutation)] if mutation is not None else None
    if mut is None or mut.block is None:
        return Blocks()
    return replace(Blocks(), **{mut.block: mut.factory})
