"""The update datapath of on-chip learning (docs/spec.md section 9.2 step 5)."""

from amaranth.hdl import Const, Module, Signal, signed, unsigned
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.learnconfig import FRACTION_BITS


class QUpdate(wiring.Component):
    """One exact fixed-point Q update; purely combinational::

        t   = rho + ((gamma * m) >> 16)                  (W + 1 bits, exact)
        new = sat_W(q_old + ((alpha * (t - q_old)) >> 16))  (t - q_old: W + 2 bits, exact)

    ``>>`` is an arithmetic shift (floor division by 65536), as in
    :func:`qaccel.learnconfig.update_value`. Two multipliers by unsigned 16-bit
    fractions (17-bit signed operands, zero-extended), then the adds and the
    saturation. The multipliers take the hyperparameters as run-time inputs.

    Parameters
    ----------
    q_bits : int
        W.
    alpha, gamma : int, optional
        Elaboration-time constants for alpha_q and gamma_q (a design per
        hyperparameter pair): each multiplier then folds into a few adders.
        The ``alpha``/``gamma`` inputs are then ignored. Default: run-time inputs.

    Members
    -------
    q_old, m, rho : ``In(signed(W))``
        The entry's value before the update, the bootstrap value m (max of
        the next row, SARSA's next entry, or 0) and the reward.
    alpha, gamma : ``In(16)``
        alpha_q and gamma_q (fractions of 65536).
    new : ``Out(signed(W))``
        The updated value, clamped to [-2^(W-1), 2^(W-1) - 1].
    clamped : ``Out(1)``
        1 when the clamp changed the value (the run's ``saturated``).
    """

    def __init__(self, q_bits, alpha=None, gamma=None):
        self.q_bits = q_bits
        for name, v in (("alpha", alpha), ("gamma", gamma)):
            if v is not None and not (isinstance(v, int) and 0 <= v < 1 << FRACTION_BITS):
                raise ValueError(f"QUpdate {name}: expected a 16-bit fraction 0..65535, got {v!r}")
        self.alpha_const, self.gamma_const = alpha, gamma
        super().__init__({
            "q_old": In(signed(q_bits)), "m": In(signed(q_bits)), "rho": In(signed(q_bits)),
            "alpha": In(unsigned(FRACTION_BITS)), "gamma": In(unsigned(FRACTION_BITS)),
            "new": Out(signed(q_bits)), "clamped": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        w = self.q_bits
        gamma = Signal(signed(FRACTION_BITS + 1))
        alpha = Signal(signed(FRACTION_BITS + 1))
        m.d.comb += [   # zero-extended: non-negative
            gamma.eq(self.gamma if self.gamma_const is None else Const(self.gamma_const, FRACTION_BITS)),
            alpha.eq(self.alpha if self.alpha_const is None else Const(self.alpha_const, FRACTION_BITS)),
        ]
        bootstrap = Signal(signed(w))                               # (gamma * m) >> 16: |.| < 2^(W-1)
        t = Signal(signed(w + 1))
        diff = Signal(signed(w + 2))
        step = Signal(signed(w + 2))                                # (alpha * diff) >> 16
        raw = Signal(signed(w + 3))
        m.d.comb += [
            bootstrap.eq((gamma * self.m) >> FRACTION_BITS),
            t.eq(self.rho + bootstrap),
            diff.eq(t - self.q_old),
            step.eq((alpha * diff) >> FRACTION_BITS),
            raw.eq(self.q_old + step),
        ]
        lo, hi = -(1 << (w - 1)), (1 << (w - 1)) - 1
        with m.If(raw > hi):
            m.d.comb += [self.new.eq(hi), self.clamped.eq(1)]
        with m.Elif(raw < lo):
            m.d.comb += [self.new.eq(lo), self.clamped.eq(1)]
        with m.Else():
            m.d.comb += self.new.eq(raw)
        return m
