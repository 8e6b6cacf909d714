"""Slippery dynamics: the stochastic environment of docs/spec.md section 7."""

from amaranth.hdl import Module, Mux
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.actions import action_set


def drive_slipped_action(m, actions, action_in, k, enable, action):
    """Add to ``m`` the action half of the slip: ``action`` is ``action_in``'s counter-clockwise
    neighbour when ``enable`` and ``k`` = 1, its clockwise neighbour when ``enable`` and ``k`` = 2,
    else ``action_in`` (combinational). Shared by :class:`Slip` and the pipelined top, which
    registers ``k`` ahead (:mod:`gateware.tops.pipelined`).

    Written with ``Mux`` only, so that the generated Verilog is continuous assignments: an
    ``always @*`` block whose inputs never change after power-up (a start cell whose action stays
    0) is never run by Icarus Verilog, and would leave its outputs X."""
    ccw, cw = action_in, action_in
    for code in range(actions.n):
        ccw = Mux(action_in == code, actions.ccw(code), ccw)
        cw = Mux(action_in == code, actions.cw(code), cw)
    m.d.comb += action.eq(Mux(enable & (k == 1), ccw, Mux(enable & (k == 2), cw, action_in)))


class Slip(wiring.Component):
    """Replaces the chosen action by a neighbour with probability 1/3 each; combinational.

    ``k = (((r >> 19) & 0x1FFF) * 3) >> 13`` (:func:`qaccel.prng.slip_draw`):
    k = 0 keeps the action, k = 1 takes its counter-clockwise neighbour and
    k = 2 its clockwise neighbour (:meth:`qaccel.actions.ActionSet.ccw` /
    :meth:`~qaccel.actions.ActionSet.cw`). With ``enable`` 0 the action passes
    through unchanged (docs/spec.md section 4 exactly).

    Parameters
    ----------
    n_actions : int
        4 or 8.

    Members
    -------
    r : ``In(32)``
        This step's PRNG draw (the same ``r`` the epsilon-greedy block uses).
    enable : ``In(1)``
        The run's ``slippery`` setting.
    action_in : ``In(A)``
        The chosen action.
    action : ``Out(A)``
        The executed action.
    k : ``Out(2)``
        The slip draw (0, 1 or 2), whether or not ``enable`` is set.
    """

    def __init__(self, n_actions):
        self.actions = action_set(n_actions)
        a = self.actions.bits
        super().__init__({
            "r": In(32), "enable": In(1), "action_in": In(a),
            "action": Out(a), "k": Out(2),
        })

    def elaborate(self, platform):
        m = Module()
        u = self.r[19:32]                      # (r >> 19) & 0x1FFF, 13 bits
        m.d.comb += self.k.eq((u + (u << 1))[13:15])  # (u * 3) >> 13, u * 3 < 2**15
        drive_slipped_action(m, self.actions, self.action_in, self.k, self.enable, self.action)
        return m
