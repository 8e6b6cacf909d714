"""The deliberately broken pipelined learners: one or more per property of
:mod:`gateware.formal.pipelined_harness`, each of which sby must refute.

:class:`~gateware.learn.pipelined.PipelinedLearner` has no ``blocks`` hook (and
gateware/learn/pipelined.py is not changed for verification), so a broken variant is a
subclass that overrides one step of its ``elaborate`` (docs/formal.md, "Broken variants: one
style"): it calls the real step and then either overrides one of that step's signals (a later
assignment wins in Amaranth) or gives one block the class of its faulty twin before it is
elaborated (the faulty twin has the same constructor and signature). The ``ready_ignored``
fault is in the harness's ready wire, as for the classic learner. See docs/formal.md,
"The pipelined learner".
"""

from types import SimpleNamespace

from amaranth.hdl import Module, Signal

from qaccel.learnconfig import FRACTION_BITS

from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.learn.pipelined import PipelinedLearner
from .broken import Mutation, NoBumpCoordUnit

__all__ = ["NoBumpPipelined", "LateStepLimitPipelined", "ExtraEpisodePipelined", "NoFloorTwoCycleSchedule",
           "NoFloorPipelined", "ForgetfulSaturationPipelined", "IgnorePSInterlockPipelined",
           "RepeatingP1Pipelined", "PIPELINED_MUTATIONS", "PIPELINED_DEFAULT_MUTATION",
           "pipelined_mutation_name", "pipelined_class_for"]


class NoBumpPipelined(PipelinedLearner):
    """Every coordinate unit of both candidate steps is a :class:`~gateware.formal.broken.NoBumpCoordUnit`
    (bump stuck at 0): a move off the grid is taken."""

    def _blocks(self, m):
        e = super()._blocks(m)
        for k in e.cand:
            for cu in k.cus:
                cu.__class__ = NoBumpCoordUnit
        return e


class LateStepLimitPipelined(PipelinedLearner):
    """The step limit is late by one: a step is the episode's last when its number is max_steps + 1."""

    def _control(self, m, e):
        super()._control(m, e)
        with m.If(e.take):
            m.d.sync += e.last_cut.eq(e.new_steps == e.cfg["max_steps"] + 1)


class ExtraEpisodePipelined(PipelinedLearner):
    """The last-episode comparator is late by one: one episode (and record) too many."""

    def _episode_end(self, m, e):
        super()._episode_end(m, e)
        m.d.comb += e.last_ep.eq(e.episode == e.cfg["episodes"])


class NoFloorTwoCycleSchedule(EpsilonSchedule):
    """The two-cycle epsilon schedule without the ``max(e_min, ...)`` floor: ``e`` decays to
    ``(e * decay_q) >> 16`` and may fall below ``e_min``."""

    def elaborate(self, platform):
        m = Module()
        prod = Signal(FRACTION_BITS)
        changed = Signal()
        m.d.sync += [prod.eq((self.e * self.decay_q) >> FRACTION_BITS), changed.eq(self.load | self.decay)]
        m.d.comb += [self.e_next.eq(prod), self.ready.eq(~changed)]
        with m.If(self.load):
            m.d.sync += self.e.eq(self.e0)
        with m.Elif(self.decay):
            m.d.sync += self.e.eq(self.e_next)
        return m


class NoFloorPipelined(PipelinedLearner):
    """The epsilon schedule is a :class:`NoFloorTwoCycleSchedule`."""

    def _blocks(self, m):
        e = super()._blocks(m)
        e.eps.__class__ = NoFloorTwoCycleSchedule
        return e


class ForgetfulSaturationPipelined(PipelinedLearner):
    """The ``saturated`` flag is not sticky: a write that does not clamp clears it."""

    def _update(self, m, e):
        super()._update(m, e)
        with m.If(e.write & ~e.clamped):
            m.d.sync += e.saturated.eq(0)


class IgnorePSInterlockPipelined(PipelinedLearner):
    """The exact mode's interlock does not look at PS: a step whose row has an update in PS (written
    in this very cycle) is taken, and P1 takes its m while an update of its landing row is in PS."""

    def _interlock(self, m, e):
        view = SimpleNamespace(**vars(e))
        view.p = e.p[:-1]
        super()._interlock(m, view)
        for name, value in vars(view).items():
            if name != "p":
                setattr(e, name, value)


class RepeatingP1Pipelined(PipelinedLearner):
    """P1 stays valid when it moves on without a new step: a step's update is written twice."""

    def _update(self, m, e):
        super()._update(m, e)
        with m.If(~e.take & e.move1):
            m.d.sync += e.p[0].valid.eq(1)


#: Broken pipelined learners by name (:class:`~gateware.formal.broken.Mutation`: the property broken,
#: ``block`` None, ``factory`` the broken subclass -- None for the harness's ready wire -- what goes wrong).
PIPELINED_MUTATIONS = {
    "no_bump": Mutation("position", None, NoBumpPipelined,
                        "the coordinate units never report a bump: a move off the grid is taken"),
    "late_step_limit": Mutation("step_bound", None, LateStepLimitPipelined,
                                "the step limit is late by one (new_steps == max_steps + 1)"),
    "extra_episode": Mutation("record_count", None, ExtraEpisodePipelined,
                              "the last-episode comparator is late by one: one episode (and record) too many"),
    "ready_ignored": Mutation("stream", None, None,
                              "the learner sees ready stuck at 1: a record the consumer has not taken is lost"),
    "no_epsilon_floor": Mutation("epsilon_floor", None, NoFloorPipelined,
                                 "the epsilon schedule decays without the max(e_min, ...) floor"),
    "forgetful_saturation": Mutation("saturation", None, ForgetfulSaturationPipelined,
                                     "saturated is cleared by a later write that does not clamp"),
    "interlock_ignores_ps": Mutation("interlock", None, IgnorePSInterlockPipelined,
                                     "the interlock ignores PS: a step is taken while its row's update is in PS"),
    "repeating_p1": Mutation("write_order", None, RepeatingP1Pipelined,
                             "P1 stays valid after moving on: a step's update is written twice"),
}

#: The broken variant ``broken=True`` means for each pipelined property.
PIPELINED_DEFAULT_MUTATION = {mut.prop: name for name, mut in reversed(PIPELINED_MUTATIONS.items())}


def pipelined_mutation_name(mutation):
    """``mutation`` if it is a key of :data:`PIPELINED_MUTATIONS` (or None); ValueError otherwise."""
    if mutation is not None and mutation not in PIPELINED_MUTATIONS:
        raise ValueError(f"unknown pipelined mutation {mutation!r}; expected one of "
                         f"{', '.join(PIPELINED_MUTATIONS)}")
    return mutation


def pipelined_class_for(mutation=None):
    """The learner class of ``mutation`` (None, or a fault in the harness: the real
    :class:`~gateware.learn.pipelined.PipelinedLearner`)."""
    mut = PIPELINED_MUTATIONS[pipelined_mutation_name(mutation)] if mutation is not None else None
    return PipelinedLearner if mut is None or mut.factory is None else mut.factory
