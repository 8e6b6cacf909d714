"""What one on-chip learning run is asked to do, in the integers the hardware uses (docs/spec.md section 9).

A contract module: the fixed-point software model (:mod:`sw.learn`), every
learning backend and ``qaccel learn`` take their numbers from a
:class:`LearnConfig`, and the update rule from :func:`update_value`, so the
model and the gateware cannot drift apart in how they round.

- :class:`LearnConfig` holds only integers (and the algorithm's name). It
  checks its own fields and raises :class:`~qaccel.errors.FieldError` naming
  the field; :meth:`LearnConfig.make` takes the reals a user gives (alpha 0.1,
  epsilon 1.0, rewards in reward units), checks them, chooses F, and
  quantises (docs/spec.md section 9.1 and 9.5).
- :func:`fraction16` is the 16-bit fraction of alpha, gamma, the epsilon
  thresholds and the decay: min(65535, round(x * 65536)), half to even.
- :func:`quantise_table` turns a float Q-table (``--qtable-init``) into W-bit
  integers at F, an error (never a clip) for a value that does not fit.
- :func:`sat` and :func:`update_value` are the update of docs/spec.md section 9.2, on
  Python's exact integers (``>>`` of a negative int is floor division, as
  the spec requires).
"""

import math
from dataclasses import dataclass, fields

import numpy as np

from .ecc import MODES as ECC_MODES
from .maps.starts import STARTS
from .errors import FieldError, UserError
from .prng import EPSILON_BITS
from .rewards import PRESETS, THESIS, Rewards
from .runconfig import DEFAULT_COUNTER_BITS, bits_for
from .word import pack_word

ALGOS = ("q", "sarsa", "double")
#: The bit of a step's draw that picks the table a double Q-learning step updates (docs/spec.md 9.10); it is
#: free in section 9.2 only with 4 actions (the random action uses bits 16-17) and --ties lowest.
DOUBLE_TABLE_BIT = 18
#: ``--ties`` (docs/spec.md section 11.3); ``--starts`` is :data:`qaccel.maps.STARTS` (section 11.2).
TIES = ("lowest", "random")

#: Defaults of a run (thesis Table 3.4 and docs/spec.md section 9.5).
ALPHA, GAMMA, EPSILON_START, EPSILON_DECAY, EPSILON_MIN = 0.1, 0.99, 1.0, 0.995, 0.01
DEFAULT_Q_BITS = 16
#: ``--q-bits`` range: a 2-bit value is the narrowest signed number with a sign and a magnitude.
MIN_Q_BITS, MAX_Q_BITS = 2, 32
#: Counters (episodes, steps) are at most 32 bits wide in hardware.
MAX_COUNT = 2 ** 32 - 1
#: The largest ``--lag`` (docs/spec.md 9.8): the model keeps the writes in flight, any D is defined.
MAX_LAG = 1024
#: The 16-bit fractions alpha_q, gamma_q, decay_q and the epsilon thresholds.
FRACTION_BITS = EPSILON_BITS
FRACTION_MAX = 2 ** FRACTION_BITS - 1
#: An eight-learner job (docs/spec.md section 9.7): the width of its run index, so at most
#: MAX_RUNS runs, and the runs of the flow's job (enough that the learners whose runs end early
#: take waiting ones and the datapath stays busy but for the last runs).
RUN_BITS = 8
MAX_RUNS = 2 ** RUN_BITS - 1
FLOW_RUNS = 128


def fraction16(x):
    """min(65535, round(x * 65536)), round half to even: a 16-bit fraction (docs/spec.md section 9.1).

    ``x`` is a real in [0, 1]; x * 65536 is exact in binary floating point, so
    Python's :func:`round` (half to even) gives the spec's rounding exactly.
    """
    return min(FRACTION_MAX, int(round(float(x) * 2 ** FRACTION_BITS)))


def q_range(q_bits):
    """(lowest, highest) value of a signed ``q_bits``-bit integer."""
    return -(1 << (q_bits - 1)), (1 << (q_bits - 1)) - 1


def sat(x, q_bits):
    """``x`` clamped to the signed ``q_bits``-bit range [-2^(W-1), 2^(W-1) - 1]."""
    lo, hi = q_range(q_bits)
    return lo if x < lo else hi if x > hi else x


def update_value(q_old, rho, m, cfg):
    """One update of docs/spec.md section 9.2: ``(new value, clamped)``.

        t   = rho + ((gamma_q * m) >> 16)
        new = sat_W(q_old + ((alpha_q * (t - q_old)) >> 16))

    on exact integers; ``clamped`` is True when the unclamped result lay
    outside the W-bit range (the run then reports ``saturated``).
    """
    t = rho + ((cfg.gamma_q * m) >> FRACTION_BITS)
    raw = q_old + ((cfg.alpha_q * (t - q_old)) >> FRACTION_BITS)
    new = sat(raw, cfg.q_bits)
    return new, new != raw


def next_epsilon(e, cfg):
    """The threshold of the next episode (docs/spec.md section 9.2 step 6): max(e_min, (e * decay_q) >> 16)."""
    return max(cfg.eps_min, (e * cfg.decay_q) >> FRACTION_BITS)


def default_max_steps(rows, cols):
    """The trainer's step limit: 100 for up to 16 states, 200 for up to 64, else 4 * rows * cols
    (the same rule as :func:`sw.env.default_max_steps`)."""
    n = rows * cols
    return 100 if n <= 16 else 200 if n <= 64 else 4 * n


def default_q_frac(q_bits, rewards):
    """The largest F in 0..W-2 with max(|R_T|, |R_O|, |R_E|, 1) <= 2^(W-2-F) (docs/spec.md section 9.5),
    so that the rewards use at most a quarter of the range; 0 when no F qualifies
    (a reward that then does not fit at F = 0 is reported by :meth:`LearnConfig.make`)."""
    big = max(abs(rewards.step), abs(rewards.obstacle), abs(rewards.goal), abs(rewards.wall), 1.0)
    for f in range(q_bits - 2, -1, -1):
        if big <= 2.0 ** (q_bits - 2 - f):
            return f
    return 0


def fixed_range_text(q_bits, q_frac):
    """The real range of W-bit values at F, as text: ``-2 .. 1.99993896484375``."""
    lo, hi = q_range(q_bits)
    return f"{lo / 2 ** q_frac!r} .. {hi / 2 ** q_frac!r}"


def _is_int(v):
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _is_real(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True, kw_only=True)
class LearnConfig:
    """The integers of one learning run (docs/spec.md section 9.1).

    ``algo`` "q", "sarsa" or "double" (section 9.10: 4 actions, ``ties`` "lowest"); ``episodes`` and ``max_steps`` 1..2^32-1;
    ``n_actions`` 4 or 8; ``q_bits`` W (2..32) and ``q_frac`` F (0..W-1) of
    the Q values; ``alpha_q`` (1..65535), ``gamma_q`` and ``decay_q``
    (0..65535) 16-bit fractions; ``eps0`` and ``eps_min`` 16-bit epsilon
    thresholds; ``r_step``, ``r_obstacle``, ``r_goal`` the rewards R_T, R_O,
    R_E as signed W-bit integers at F; ``seed`` the non-zero 32-bit xorshift32
    seed; ``slippery``; ``episode_bits`` and ``step_bits`` the hardware counter
    widths (None: 8, widened to fit ``episodes`` and ``max_steps``; given
    widths must fit them); ``ecc`` the code of the learner's memories (docs/spec.md
    section 10; the model ignores it); ``r_wall`` R_W, a blocked move's reward (docs/spec.md
    section 11.1; None: R_T); ``starts`` "fixed" or "random" (exploring starts, section 11.2);
    ``ties`` "lowest" or "random" (section 11.3); ``lag`` D of section 9.8 (0: exact; Q-learning only).

    The defaults are the thesis run (Table 3.4, thesis rewards, W = 16,
    F = 14): ``LearnConfig(episodes=N, max_steps=L) == LearnConfig.make(N, L)``.
    Build one from reals with :meth:`make`.
    """

    algo: str = "q"
    episodes: int
    max_steps: int
    n_actions: int = 4
    q_bits: int = DEFAULT_Q_BITS
    q_frac: int = 14
    alpha_q: int = 6554
    gamma_q: int = 64881
    eps0: int = 65535
    eps_min: int = 655
    decay_q: int = 65208
    r_step: int = 0
    r_obstacle: int = 0
    r_goal: int = 1 << 14
    seed: int = 1
    slippery: bool = False
    episode_bits: int = None
    step_bits: int = None
    ecc: str = "none"
    r_wall: int = None
    starts: str = "fixed"
    ties: str = "lowest"
    lag: int = 0

    def __post_init__(self):
        if self.r_wall is None:
            object.__setattr__(self, "r_wall", self.r_step)
        def need(name, ok, expected):
            value = getattr(self, name)
            if not ok(value):
                raise FieldError(name, value, expected)

        need("algo", lambda v: v in ALGOS, "q, sarsa or double")
        need("episodes", lambda v: _is_int(v) and 1 <= v <= MAX_COUNT, f"an integer 1..{MAX_COUNT}")
        need("max_steps", lambda v: _is_int(v) and 1 <= v <= MAX_COUNT, f"an integer 1..{MAX_COUNT}")
        need("n_actions", lambda v: _is_int(v) and v in (4, 8), "4 or 8")
        need("q_bits", lambda v: _is_int(v) and MIN_Q_BITS <= v <= MAX_Q_BITS,
             f"an integer {MIN_Q_BITS}..{MAX_Q_BITS}")
        need("q_frac", lambda v: _is_int(v) and 0 <= v < self.q_bits, f"an integer 0..{self.q_bits - 1} (below W)")
        need("alpha_q", lambda v: _is_int(v) and 1 <= v <= FRACTION_MAX, f"an integer 1..{FRACTION_MAX}")
        for name in ("gamma_q", "decay_q", "eps0", "eps_min"):
            need(name, lambda v: _is_int(v) and 0 <= v <= FRACTION_MAX, f"an integer 0..{FRACTION_MAX}")
        lo, hi = q_range(self.q_bits)
        for name in ("r_step", "r_obstacle", "r_goal", "r_wall"):
            need(name, lambda v: _is_int(v) and lo <= v <= hi, f"a signed {self.q_bits}-bit integer {lo}..{hi}")
        need("starts", lambda v: v in STARTS, f"one of {', '.join(STARTS)}")
        need("ties", lambda v: v in TIES, f"one of {', '.join(TIES)}")
        need("lag", lambda v: _is_int(v) and 0 <= v <= MAX_LAG, f"an integer 0..{MAX_LAG} (docs/spec.md 9.8)")
        need("lag", lambda v: v == 0 or self.algo == "q",
             f"0 with --algo {self.algo} (only Q-learning has a lagged form, docs/spec.md 9.8)")
        if self.algo == "double":   # bit 18 of the draw picks the table: it must be free (docs/spec.md 9.10)
            need("n_actions", lambda v: v == 4, "4 with --algo double (with 8 the random action uses bit 18 of "
                 "the draw, which picks the table to update; docs/spec.md 9.10)")
            need("ties", lambda v: v == "lowest", "lowest with --algo double (--ties random uses bit 18 of the "
                 "draw, which picks the table to update; docs/spec.md 9.10)")
        need("seed", lambda v: _is_int(v) and 1 <= v <= 0xFFFF_FFFF,
             "a non-zero 32-bit value 1..4294967295 (xorshift32 stays at 0 forever)")
        need("slippery", lambda v: isinstance(v, (bool, np.bool_)), "True or False")
        need("ecc", lambda v: v in ECC_MODES, f"one of {', '.join(ECC_MODES)}")
        for name, count in (("episode_bits", self.episodes), ("step_bits", self.max_steps)):
            width = getattr(self, name)
            if width is None:
                object.__setattr__(self, name, max(DEFAULT_COUNTER_BITS, bits_for(count)))
                continue
            need(name, lambda v: _is_int(v) and 1 <= v <= 32, "an integer 1..32")
            need(name, lambda v: v >= bits_for(count),
                 f"at least {bits_for(count)} to hold {count} (the {name.split('_')[0]} counter)")
        for f in fields(self):  # plain ints and bools, whatever numpy types came in
            v = getattr(self, f.name)
            object.__setattr__(self, f.name, v if isinstance(v, str) else
                               bool(v) if f.name == "slippery" else int(v))

    @property
    def rewards(self):
        """The rewards as reals (integers / 2^F), a :class:`~qaccel.rewards.Rewards`."""
        s = 2.0 ** self.q_frac
        return Rewards(step=self.r_step / s, obstacle=self.r_obstacle / s, goal=self.r_goal / s,
                       wall=self.r_wall / s)

    def as_dict(self):
        """The fields by name; ``r_wall`` is left out while it equals ``r_step`` (it then follows R_T, so
        ``LearnConfig(**{**cfg.as_dict(), "r_step": x})`` keeps R_W = R_T, and a run without a wall
        reward records what it recorded before walls existed), and ``lag`` while it is 0."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if (f.name != "r_wall" or self.r_wall != self.r_step) and (f.name != "lag" or self.lag)}

    @classmethod
    def make(cls, episodes, max_steps=None, algo="q", alpha=ALPHA, gamma=GAMMA,
             epsilon_start=EPSILON_START, epsilon_decay=EPSILON_DECAY, epsilon_min=EPSILON_MIN,
             rewards=None, q_bits=DEFAULT_Q_BITS, q_frac=None, seed=1, slippery=False, n_actions=4,
             episode_bits=None, step_bits=None, grid=None, ecc="none", starts="fixed", ties="lowest", lag=0):
        """Check the reals of a run and quantise them (docs/spec.md sections 9.1 and 9.5).

        ``rewards`` a :class:`~qaccel.rewards.Rewards`, a preset name
        (``"thesis"``, ``"warehouse"``, ``"indoor"``) or None (thesis);
        ``q_frac`` None chooses F by :func:`default_q_frac`; ``max_steps`` None
        takes :func:`default_max_steps` of ``grid`` (a
        :class:`~qaccel.maps.GridMap`). Raises :class:`~qaccel.errors.FieldError`
        naming the argument (``alpha``, ``epsilon_start``, ``rewards.goal``, ...).
        """
        def need(name, value, ok, expected):
            if not ok(value):
                raise FieldError(name, value, expected)

        need("algo", algo, lambda v: v in ALGOS, "q, sarsa or double")
        for name, value in (("episodes", episodes), ("max_steps", max_steps)):
            if value is None and name == "max_steps":
                if grid is None:
                    raise FieldError("max_steps", None, "a step limit (or a grid to take the default from)")
                max_steps = value = default_max_steps(grid.rows, grid.cols)
            need(name, value, _is_int, "an integer")
            need(name, value, lambda v: v >= 1, "at least 1")
            need(name, value, lambda v: v <= MAX_COUNT,
                 f"at most {MAX_COUNT} (the hardware counters are at most 32 bits wide)")
        need("alpha", alpha, _is_real, "a number")
        need("alpha", alpha, lambda v: 0 < v <= 1, "0 < alpha <= 1")
        need("alpha", alpha, lambda v: fraction16(v) >= 1,
             "at least 2^-17 = 7.63e-06 (alpha_q = round(alpha * 65536) must not be 0)")
        for name, value, expected in (("gamma", gamma, "0 <= gamma <= 1"),
                                      ("epsilon_start", epsilon_start, "a probability 0 <= p <= 1"),
                                      ("epsilon_min", epsilon_min, "a probability 0 <= p <= 1")):
            need(name, value, _is_real, "a number")
            need(name, value, lambda v: 0 <= v <= 1, expected)
        need("epsilon_decay", epsilon_decay, _is_real, "a number")
        need("epsilon_decay", epsilon_decay, lambda v: 0 < v <= 1, "0 < decay <= 1")
        if rewards is None:
            rewards = THESIS
        elif isinstance(rewards, str):
            need("rewards", rewards, lambda v: v in PRESETS, f"a preset name ({', '.join(PRESETS)})")
            rewards = PRESETS[rewards]
        need("rewards", rewards, lambda v: isinstance(v, Rewards), "a Rewards or a preset name")
        need("q_bits", q_bits, lambda v: _is_int(v) and MIN_Q_BITS <= v <= MAX_Q_BITS,
             f"an integer {MIN_Q_BITS}..{MAX_Q_BITS}")
        if q_frac is None:
            q_frac = default_q_frac(q_bits, rewards)
        need("q_frac", q_frac, lambda v: _is_int(v) and 0 <= v < q_bits,
             f"an integer 0..{q_bits - 1} (below --q-bits {q_bits})")
        lo, hi = q_range(q_bits)
        ints = {}
        for name in ("step", "obstacle", "goal", "wall"):
            value = getattr(rewards, name)
            scaled = float(value) * 2.0 ** q_frac
            r = int(round(scaled)) if math.isfinite(scaled) else hi + 1  # half to even
            need(f"rewards.{name}", value, lambda v: lo <= r <= hi,
                 f"a reward that fits {q_bits}-bit fixed point with {q_frac} fraction bits "
                 f"({fixed_range_text(q_bits, q_frac)}); give more --q-bits or a smaller --q-frac")
            ints[name] = r
        return cls(algo=algo, episodes=int(episodes), max_steps=int(max_steps), n_actions=n_actions,
                   q_bits=int(q_bits), q_frac=int(q_frac),
                   alpha_q=fraction16(alpha), gamma_q=fraction16(gamma),
                   eps0=fraction16(epsilon_start), eps_min=fraction16(epsilon_min),
                   decay_q=fraction16(epsilon_decay),
                   r_step=ints["step"], r_obstacle=ints["obstacle"], r_goal=ints["goal"], r_wall=ints["wall"],
                   seed=seed, slippery=slippery, episode_bits=episode_bits, step_bits=step_bits, ecc=ecc,
                   starts=starts, ties=ties, lag=lag)


def quantise_table(q, q_bits, q_frac, where="Q-table", shape=None):
    """A float Q-table as signed ``q_bits``-bit integers at ``q_frac``: an int64 array.

    Round half to even (docs/spec.md section 6); a value that does not fit, a NaN or an
    infinity, a non-numeric array or one whose shape is not ``shape`` (default:
    any (n, 4) or (n, 8)) raises :class:`~qaccel.errors.UserError` naming
    ``where`` and the entry [state, action] -- never a silent clip.
    """
    q = np.asarray(q)
    if q.dtype.kind not in "fiu" or q.dtype == np.bool_:
        raise UserError(f"{where}: dtype {q.dtype} is not numeric; expected a float array")
    if shape is not None:
        if q.shape != tuple(shape):
            raise UserError(f"{where}: shape {q.shape}; expected {tuple(shape)} "
                            f"(one row per cell of the map, one column per action)")
    elif q.ndim != 2 or q.shape[1] not in (4, 8):
        raise UserError(f"{where}: shape {q.shape}; expected (states, 4) or (states, 8)")
    lo, hi = q_range(q_bits)
    out = np.zeros(q.shape, dtype=np.int64)
    for (s, a), v in np.ndenumerate(q):
        v = float(v)
        if not math.isfinite(v):
            raise UserError(f"{where}: entry [{s}, {a}] is {v}; expected finite numbers")
        scaled = v * 2.0 ** q_frac
        r = round(scaled) if math.isfinite(scaled) else hi + 1  # half to even
        if not lo <= r <= hi:
            raise UserError(f"{where}: entry [{s}, {a}] = {v!r} does not fit {q_bits}-bit fixed point with "
                            f"{q_frac} fraction bits ({fixed_range_text(q_bits, q_frac)}); "
                            f"expected a table in that range, or more --q-bits / a smaller --q-frac")
        out[s, a] = r
    return out


def policy_words(q, q_bits):
    """The policy memory word of every row of the integer table ``q`` (docs/spec.md section 9.3):
    (argmax << W) | (row maximum & (2^W - 1)), the lowest code winning a tie."""
    words = []
    for row in q:
        row = [int(v) for v in row]
        best = max(row)
        words.append(pack_word(row.index(best), best, q_bits))
    return words
