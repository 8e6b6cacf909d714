"""The deliberately broken variants of the eight-learner top, each of which the bounded checks must refute.

Each is a subclass of the real :class:`~gateware.learn.eight.EightLearners` (same
constructor, same ports) that overrides one of its named rules -- a small method of
``elaborate``'s sub-blocks -- with a one-line fault; the harness
(:class:`~gateware.formal.eight_harness.EightHarness`) builds the broken class in place of
the real one (:func:`eight_class`). See docs/formal.md, "The eight-learner top" and "Broken
variants: one style".
"""

from amaranth.hdl import Cat

from gateware.learn.eight import EightLearners

__all__ = ["AgentReusedLearner", "LimitLateLearner", "FloorMissingLearner", "BumpIgnoredLearner",
           "StallIgnoredLearner", "OtherBankLearner", "RunReusedLearner", "EIGHT_MUTATIONS",
           "eight_mutation_name", "eight_class"]


class AgentReusedLearner(EightLearners):
    """Two ring slots given one learner: slot k takes learner ``k & 0b110`` while the ring fills."""

    def _slot_agent(self, fill):
        return fill & 0b110


class LimitLateLearner(EightLearners):
    """The step limit tested one step late: an episode may run ``max_steps + 1`` steps."""

    def _limit_reached(self, steps, max_steps):
        return steps == max_steps


class FloorMissingLearner(EightLearners):
    """The epsilon floor dropped: the decayed threshold may fall below ``e_min``."""

    def _epsilon_floor(self, e_prod, e_min):
        return e_prod


class BumpIgnoredLearner(EightLearners):
    """The grid edge ignored: a move off the grid is taken (the target wraps)."""

    def _move_target(self, cu, pos):
        return Cat(cu.tb, cu.ta)


class StallIgnoredLearner(EightLearners):
    """The outputs' back-pressure ignored: the ring runs while a record or a table row is held."""

    def _ring_runs(self, held):
        return 1


class OtherBankLearner(EightLearners):
    """A learner's update written into another learner's bank (``agent ^ 1``)."""

    def _bank(self, agent):
        return agent ^ 1


class RunReusedLearner(EightLearners):
    """Every learner given run 0: the run index never advances."""

    def _run_after(self, next_run):
        return next_run + 0


#: Broken variants of the eight-learner top by name: the class built in place of the real one.
EIGHT_MUTATIONS = {
    "agent_reused": AgentReusedLearner,
    "limit_late": LimitLateLearner,
    "floor_missing": FloorMissingLearner,
    "bump_ignored": BumpIgnoredLearner,
    "stall_ignored": StallIgnoredLearner,
    "other_bank": OtherBankLearner,
    "run_reused": RunReusedLearner,
}


def eight_mutation_name(mutation):
    """``mutation`` if it is a key of :data:`EIGHT_MUTATIONS` (or None); ValueError otherwise."""
    if mutation is not None and mutation not in EIGHT_MUTATIONS:
        raise ValueError(f"unknown mutation {mutation!r}; expected one of {', '.join(EIGHT_MUTATIONS)}")
    return mutation


def eight_class(mutation=None):
    """The class of the eight-learner top for ``mutation`` (None: the real
    :class:`~gateware.learn.eight.EightLearners`)."""
    return EightLearners if eight_mutation_name(mutation) is None else EIGHT_MUTATIONS[mutation]
