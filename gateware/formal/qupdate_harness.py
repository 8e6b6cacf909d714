"""The formal harness of the learner's update datapath alone: :class:`QUpdateHarness` (docs/formal.md,
property ``update_exact``)."""

from amaranth.hdl import Elaboratable, Module, Signal, signed

from qaccel.learnconfig import FRACTION_BITS

from gateware.formal.learner_broken import LEARNER_MUTATIONS, learner_mutation_name
from gateware.formal.learner_harness import LEARNER_DEFAULT_CONFIG, _Checks, _Describe, exact_update, is_clamp
from gateware.learn.q_update import QUpdate

__all__ = ["QUpdateHarness"]


class QUpdateHarness(_Describe, Elaboratable):
    """:class:`~gateware.learn.q_update.QUpdate` alone with free inputs, against the exact update.

    ``config.q_bits`` is W; ``mutation`` a key of
    :data:`~gateware.formal.learner_broken.LEARNER_MUTATIONS` of ``update_exact`` (None: the
    real QUpdate). The checks are combinational: the harness has no registers.
    """

    props = ("update_exact",)

    def __init__(self, props=("update_exact",), config=LEARNER_DEFAULT_CONFIG, mutation=None, helpers=True,
                 covers=False):
        if tuple(props) != ("update_exact",):
            raise ValueError(f"QUpdateHarness checks update_exact only, not {tuple(props)}")
        self.config = config
        self.mutation = learner_mutation_name(mutation)
        if self.mutation is not None and LEARNER_MUTATIONS[self.mutation].block != "update":
            raise ValueError(f"mutation {mutation!r} is of the learner top, not of QUpdate alone")
        self.helpers = helpers
        self.covers = covers
        factory = LEARNER_MUTATIONS[self.mutation].factory if self.mutation else QUpdate
        w = config.q_bits
        self.dut = factory(w)
        self.q_old, self.m, self.rho = Signal(signed(w)), Signal(signed(w)), Signal(signed(w))
        self.alpha, self.gamma = Signal(FRACTION_BITS), Signal(FRACTION_BITS)
        self.asserts = []

    def ports(self):
        return [self.q_old, self.m, self.rho, self.alpha, self.gamma]

    def elaborate(self, platform):
        m = Module()
        checks = _Checks(m)
        self.asserts = checks.asserts
        dut = self.dut
        m.submodules.dut = dut
        m.d.comb += [dut.q_old.eq(self.q_old), dut.m.eq(self.m), dut.rho.eq(self.rho),
                     dut.alpha.eq(self.alpha), dut.gamma.eq(self.gamma)]
        w = self.config.q_bits
        raw, outside = exact_update(self.q_old, self.m, self.rho, self.alpha, self.gamma, w)
        checks.check("update_exact", is_clamp(dut.new, raw, w), "new == clamp_W(exact update)")
        checks.check("update_exact", dut.clamped == outside, "clamped == exact update outside W bits")
        if self.covers:
            t = self.rho + ((self.gamma * self.m) >> FRACTION_BITS)
            checks.cover("update_exact", raw > (1 << (w - 1)) - 1, "an update clamped high")
            checks.cover("update_exact", raw < -(1 << (w - 1)), "an update clamped low")
            checks.cover("update_exact", (t - self.q_old) > (1 << w), "t - q_old needs W + 2 bits")
        return m
