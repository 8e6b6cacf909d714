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
        diff = drive_difference(m, gamma, self.m, self.rho, self.q_old, w)
        drive_new_value(m, alpha, diff, self.q_old, w, self.new, self.clamped)
        return m


def drive_difference(m, gamma, mval, rho, q_old, w):
    """Add to ``m`` the first half of an update: ``t - q_old`` with t = rho + ((gamma * m) >> 16),
    exact (W + 2 bits; ``gamma`` a non-negative 17-bit signed value). Returns that signal."""
    return drive_diff(m, rho, drive_bootstrap(m, gamma, mval, w), q_old, w)


def drive_bootstrap(m, gamma, mval, w):
    """``(gamma * m) >> 16`` (W bits: |.| < 2^(W-1)); returns the signal."""
    bootstrap = Signal(signed(w), name="bootstrap")
    m.d.comb += bootstrap.eq((gamma * mval) >> FRACTION_BITS)
    return bootstrap


def drive_diff(m, rho, bootstrap, q_old, w):
    """``t - q_old`` with t = rho + bootstrap (W + 1 bits), exact in W + 2 bits; returns the signal."""
    t = Signal(signed(w + 1), name="t")
    diff = Signal(signed(w + 2), name="diff")
    m.d.comb += [t.eq(rho + bootstrap), diff.eq(t - q_old)]
    return diff


def drive_new_value(m, alpha, diff, q_old, w, new, clamped):
    """Add to ``m`` the second half: ``new`` = sat_W(q_old + ((alpha * diff) >> 16)) and
    ``clamped`` = the clamp changed it (``alpha`` a non-negative 17-bit signed value)."""
    drive_saturate(m, q_old, drive_step(m, alpha, diff, w), w, new, clamped)


def drive_step(m, alpha, diff, w):
    """``(alpha * diff) >> 16`` (W + 2 bits); returns the signal."""
    step = Signal(signed(w + 2), name="step")
    m.d.comb += step.eq((alpha * diff) >> FRACTION_BITS)
    return step


def drive_saturate(m, q_old, step, w, new, clamped):
    """``new`` = sat_W(q_old + step), ``clamped`` = the clamp changed it."""
    raw = Signal(signed(w + 3), name="raw")
    m.d.comb += raw.eq(q_old + step)
    lo, hi = -(1 << (w - 1)), (1 << (w - 1)) - 1
    with m.If(raw > hi):
        m.d.comb += [new.eq(hi), clamped.eq(1)]
    with m.Elif(raw < lo):
        m.d.comb += [new.eq(lo), clamped.eq(1)]
    with m.Else():
        m.d.comb += new.eq(raw)
