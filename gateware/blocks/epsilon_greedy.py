"""The dynamic policy block: epsilon-greedy action choice (docs/spec.md section 7, thesis future work)."""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.actions import action_set
from qaccel.prng import EPSILON_BITS


class EpsilonGreedy(wiring.Component):
    """Chooses between the stored policy's action and a random one; purely combinational.

    ``explore = (r & 0xFFFF) < epsilon``; the action is
    ``(r >> 16) & (n_actions - 1)`` when exploring, else ``policy_action``
    (:func:`qaccel.prng.explores`, :func:`qaccel.prng.random_action`).
    With ``epsilon`` 0 it never explores (docs/spec.md section 4 exactly).

    Parameters
    ----------
    n_actions : int
        4 or 8.

    Members
    -------
    r : ``In(32)``
        This step's PRNG draw (:attr:`gateware.blocks.prng.PRNG.next`).
    epsilon : ``In(16)``
        Exploration threshold.
    policy_action : ``In(A)``
        The action field read from the policy SRAM.
    action : ``Out(A)``
        The chosen action.
    explore : ``Out(1)``
        1 when the random action was chosen.
    """

    def __init__(self, n_actions):
        self.actions = action_set(n_actions)
        a = self.actions.bits
        super().__init__({
            "r": In(32), "epsilon": In(EPSILON_BITS), "policy_action": In(a),
            "action": Out(a), "explore": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        a = self.actions.bits
        m.d.comb += self.explore.eq(self.r[:16] < self.epsilon)
        # n_actions is a power of two, so & (n - 1) is the low A bits of r >> 16.
        with m.If(self.explore):
            m.d.comb += self.action.eq(self.r[16:16 + a])
        with m.Else():
            m.d.comb += self.action.eq(self.policy_action)
        return m
