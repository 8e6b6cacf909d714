"""The deliberately broken blocks of the learner proofs: one or more per property, each of which sby must refute.

As in :mod:`gateware.formal.broken` (whose faulty coordinate unit, comparator
and episode counter are reused here), each faulty block subclasses the real
one (same constructor, same signature) and overrides ``elaborate``. The
harness builds the real :class:`~gateware.learn.learner.QLearner` with the faulty
block in its place through the learner's verification hook
(:func:`learner_blocks_for` returns the :class:`~gateware.learn.learner.LearnerBlocks`
to pass). The ``ready_ignored`` fault is in the ``ready`` wire instead,
applied by :class:`~gateware.formal.learner_harness.LearnerHarness`; the
mutations of ``update_exact`` replace the :class:`~gateware.learn.q_update.QUpdate`
that :class:`~gateware.formal.qupdate_harness.QUpdateHarness` checks alone.
See docs/formal.md, "The learner top".
"""

from dataclasses import replace

from amaranth.hdl import Module, Mux, Signal, signed

from qaccel.learnconfig import FRACTION_BITS

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.counters import StepCounter
from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.learn.learner import LearnerBlocks
from gateware.learn.q_update import QUpdate
from .broken import LateComparator, Mutation, NoBumpCoordUnit, RepeatingEpisodeCounter

__all__ = ["StayPutCoordUnit", "SkippingStepCounter", "NoFloorEpsilonSchedule", "WrappingQUpdate", "NarrowQUpdate",
           "LEARNER_MUTATIONS", "LEARNER_DEFAULT_MUTATION", "learner_mutation_name", "learner_blocks_for"]


class StayPutCoordUnit(CoordUnit):
    """CoordUnit for which action 0 is a move that stays put without being a bump: the agent
    remains inside the grid, but a Q-learning step now lands on its own state without the
    now lane's forwarding, so the late lane may write the entry the now lane writes."""

    def elaborate(self, platform):
        m = Module()
        m.submodules.genuine = cu = CoordUnit(self.rows, self.cols, self.actions.n)
        m.d.comb += [cu.a.eq(self.a), cu.b.eq(self.b), cu.action.eq(self.action)]
        with m.If(self.action == 0):
            m.d.comb += [self.ta.eq(self.a), self.tb.eq(self.b), self.bump.eq(0)]
        with m.Else():
            m.d.comb += [self.ta.eq(cu.ta), self.tb.eq(cu.tb), self.bump.eq(cu.bump)]
        return m


class SkippingStepCounter(StepCounter):
    """Step counter that skips a value: from 1 an ``inc`` goes to 3 (``next`` is still
    ``count + 1``, so the step-limit comparator can be jumped over)."""

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.next.eq(self.count + 1)
        with m.If(self.clr):
            m.d.sync += self.count.eq(0)
        with m.Elif(self.inc):
            m.d.sync += self.count.eq(Mux(self.count == 1, self.count + 2, self.next))
        return m


class NoFloorEpsilonSchedule(EpsilonSchedule):
    """Epsilon schedule without the ``max(e_min, ...)`` floor: ``e`` decays to
    ``(e * decay_q) >> 16`` and may fall below ``e_min``."""

    def elaborate(self, platform):
        m = Module()
        # the schedule's second register, an output if the real schedule exposes it
        e_next = self.e_next if "e_next" in self.signature.members else Signal(FRACTION_BITS)
        prod = Signal(FRACTION_BITS)
        m.d.comb += prod.eq((Mux(self.load, self.e0, e_next) * self.decay_q) >> FRACTION_BITS)
        with m.If(self.load):
            m.d.sync += [self.e.eq(self.e0), e_next.eq(prod)]
        with m.Elif(self.decay):
            m.d.sync += [self.e.eq(e_next), e_next.eq(prod)]
        return m


def _update_datapath(m, u, diff_bits):
    """The datapath of :class:`QUpdate` on ``u``'s members with ``t - q_old`` in ``diff_bits``
    bits; returns the unclamped result (W + 3 bits)."""
    w = u.q_bits
    gamma = Signal(signed(FRACTION_BITS + 1))
    alpha = Signal(signed(FRACTION_BITS + 1))
    bootstrap = Signal(signed(w))
    t = Signal(signed(w + 1))
    diff = Signal(signed(diff_bits))
    step = Signal(signed(w + 2))
    raw = Signal(signed(w + 3))
    m.d.comb += [
        gamma.eq(u.gamma), alpha.eq(u.alpha),
        bootstrap.eq((gamma * u.m) >> FRACTION_BITS),
        t.eq(u.rho + bootstrap),
        diff.eq(t - u.q_old),
        step.eq((alpha * diff) >> FRACTION_BITS),
        raw.eq(u.q_old + step),
    ]
    return raw


class WrappingQUpdate(QUpdate):
    """QUpdate that wraps instead of saturating: ``new`` is the unclamped result
    truncated to W bits (``clamped`` is still reported)."""

    def elaborate(self, platform):
        m = Module()
        w = self.q_bits
        raw = _update_datapath(m, self, w + 2)
        m.d.comb += [self.new.eq(raw[:w]),
                     self.clamped.eq((raw > (1 << (w - 1)) - 1) | (raw < -(1 << (w - 1))))]
        return m


class NarrowQUpdate(QUpdate):
    """QUpdate whose ``t - q_old`` is W + 1 bits wide instead of W + 2: the
    difference wraps when ``t`` and ``q_old`` are far apart (the clamp is kept)."""

    def elaborate(self, platform):
        m = Module()
        w = self.q_bits
        raw = _update_datapath(m, self, w + 1)
        lo, hi = -(1 << (w - 1)), (1 << (w - 1)) - 1
        with m.If(raw > hi):
            m.d.comb += [self.new.eq(hi), self.clamped.eq(1)]
        with m.Elif(raw < lo):
            m.d.comb += [self.new.eq(lo), self.clamped.eq(1)]
        with m.Else():
            m.d.comb += self.new.eq(raw)
        return m


#: Broken variants of the learner by name (:class:`~gateware.formal.broken.Mutation`:
#: the property broken, the :class:`~gateware.learn.learner.LearnerBlocks` field replaced --
#: ``"update"`` is the QUpdate checked alone, None the harness's ready wire -- the
#: factory, what goes wrong).
LEARNER_MUTATIONS = {
    "no_bump": Mutation(
        "position", "coord_unit", NoBumpCoordUnit,
        "the coordinate unit never reports a bump: a move off the grid is taken"),
    "skipping_step_counter": Mutation(
        "step_bound", "step_counter", SkippingStepCounter,
        "the step counter skips from 1 to 3, past a step limit of 2 (or 3)"),
    "late_step_limit": Mutation(
        "step_bound", "cmp_step_limit", LateComparator,
        "the step-limit comparator is late by one (next == max_steps + 1)"),
    "extra_episode": Mutation(
        "record_count", "cmp_last_episode", LateComparator,
        "the last-episode comparator is late by one: one episode (and record) too many"),
    "ready_ignored": Mutation(
        "stream", None, None,
        "the learner sees ready stuck at 1: a record the consumer has not taken is overwritten (lost)"),
    "episode_repeat": Mutation(
        "stream", "episode_counter", RepeatingEpisodeCounter,
        "the episode counter misses its first increment: the record of episode 0 is sent twice"),
    "no_epsilon_floor": Mutation(
        "epsilon_floor", "epsilon_schedule", NoFloorEpsilonSchedule,
        "the epsilon schedule decays without the max(e_min, ...) floor"),
    "wrapping_now_update": Mutation(
        "saturation", "now_update", WrappingQUpdate,
        "the now lane's update wraps instead of saturating"),
    "wrapping_late_update": Mutation(
        "saturation", "late_update", WrappingQUpdate,
        "the late lane's update wraps instead of saturating"),
    "stay_put_move": Mutation(
        "lanes_disjoint", "coord_unit", StayPutCoordUnit,
        "action 0 stays put without a bump: both lanes may write the same entry in one cycle"),
    "wrapping_update": Mutation(
        "update_exact", "update", WrappingQUpdate,
        "QUpdate alone: wraps instead of saturating"),
    "narrow_difference": Mutation(
        "update_exact", "update", NarrowQUpdate,
        "QUpdate alone: t - q_old is W + 1 bits wide and wraps"),
}

#: The broken variant ``broken=True`` means for each learner property.
LEARNER_DEFAULT_MUTATION = {
    "position": "no_bump",
    "step_bound": "skipping_step_counter",
    "record_count": "extra_episode",
    "stream": "ready_ignored",
    "epsilon_floor": "no_epsilon_floor",
    "saturation": "wrapping_now_update",
    "lanes_disjoint": "stay_put_move",
    "update_exact": "wrapping_update",
}


def learner_mutation_name(mutation):
    """``mutation`` if it is a key of :data:`LEARNER_MUTATIONS` (or None); ValueError otherwise."""
    if mutation is not None and mutation not in LEARNER_MUTATIONS:
        raise ValueError(f"unknown learner mutation {mutation!r}; expected one of "
                         f"{', '.join(LEARNER_MUTATIONS)}")
    return mutation


def learner_blocks_for(mutation=None):
    """The :class:`~gateware.learn.learner.LearnerBlocks` of the learner for ``mutation`` (None: the
    real design): the real blocks, with the mutation's faulty block in its place."""
    mut = LEARNER_MUTATIONS[learner_mutation_name(mutation)] if mutation is not None else None
    if mut is None or mut.block is None:
        return LearnerBlocks()
    if mut.block == "update":
        raise ValueError(f"mutation {mutation!r} is of QUpdate alone (QUpdateHarness), not of the learner")
    return replace(LearnerBlocks(), **{mut.block: mut.factory})
