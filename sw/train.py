"""Tabular trainers: Q-learning, SARSA and Double Q-learning on a :class:`sw.env.GridWorld`.

One dataclass of hyperparameters (:class:`TrainConfig`, defaults from thesis
Table 3.4, checked on construction), one entry point (:func:`train`), one
function that writes a run's files (:func:`save_run`). Compiled under numba:
one step function per algorithm (``_q_learning_step``, ``_sarsa_step``,
``_double_q_step``) and one driver (``_run_episodes``) with the episode loop,
the epsilon decay and the returns, shared by all three. They run on the
environment's arrays and draw from numba's own generator, seeded inside the
compiled code, so a run is reproducible by ``cfg.seed`` (and independent of
the progress bar's chunking).

Choices, stated once:

- epsilon-greedy: with probability epsilon a uniformly random action, else
  the greedy one. During training a greedy tie is broken uniformly at random
  (an all-zero row would otherwise always pick code 0, e.g. bump left at the
  start for many episodes). The returned table's policy is ``np.argmax``
  (lowest code wins a tie, docs/spec.md section 6).
- epsilon is multiplied by ``epsilon_decay`` after each episode, floored at
  ``epsilon_min``.
- A blocked move (the grid's edge or a wall ``W``, docs/spec.md section 11.1)
  leaves the agent in place with reward ``rewards.wall``; the episode goes on.
- ``starts="random"`` (exploring starts): each episode begins at a free cell
  (``S`` or ``T``) drawn uniformly by numba's generator, one draw at the start
  of the episode (docs/spec.md section 11.2: the float trainer is not held to
  the PRNG rule of the fixed-point model). ``"fixed"`` draws nothing, so its
  runs are those of before.
- A transition into a terminal tile (O, E) does not bootstrap; a transition
  cut by the step limit (truncation) does bootstrap from the next state, since
  the limit is not part of the state the table sees.
- Double Q-learning (van Hasselt 2010; as described in the thesis "RL for a human-robot assembly team", section 2.1.2): two tables,
  each step a fair coin picks the one to update, its argmax at s' is valued
  by the other; behaviour is epsilon-greedy on their sum. The returned ``q``
  is their average (Q1 + Q2) / 2, on the same scale as the other algorithms.
"""

import json
import numbers
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from numba import njit
from tqdm import tqdm

from qaccel.errors import FieldError, UserError
from qaccel.maps import STARTS
from qaccel.thesis import ALPHA, EPSILON0, EPSILON_DECAY, EPSILON_MIN, GAMMA

from .env import THESIS, GridWorld, Rewards, default_max_steps
from .plots import greedy_trace, learning_curve, map_path

ALGOS = ("q", "sarsa", "double")
#: The algorithm codes of the compiled driver, in :data:`ALGOS` order.
Q_LEARNING, SARSA, DOUBLE_Q = 0, 1, 2


def _is_int(v):
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def _is_real(v):
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


#: What each field of :class:`TrainConfig` accepts: (field, test, what the error says is expected).
_FIELD_CHECKS = (
    ("algo", lambda v: v in ALGOS, "one of " + ", ".join(ALGOS)),
    ("episodes", lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    ("alpha", lambda v: _is_real(v) and 0 < v <= 1, "0 < alpha <= 1"),
    ("gamma", lambda v: _is_real(v) and 0 <= v <= 1, "0 <= gamma <= 1"),
    ("epsilon", lambda v: _is_real(v) and 0 <= v <= 1, "0 <= epsilon <= 1"),
    ("epsilon_decay", lambda v: _is_real(v) and 0 < v <= 1, "0 < decay <= 1"),
    ("epsilon_min", lambda v: _is_real(v) and 0 <= v <= 1, "0 <= epsilon_min <= 1"),
    ("max_steps", lambda v: v is None or (_is_int(v) and v >= 1), "an integer >= 1"),
    ("n_actions", lambda v: _is_int(v) and v in (4, 8), "4 or 8"),
    # a Rewards checks its own values are finite (qaccel.rewards)
    ("rewards", lambda v: isinstance(v, Rewards), "a qaccel.rewards.Rewards"),
    ("seed", lambda v: _is_int(v) and 0 <= v < 2**32, "an integer 0 <= seed < 2**32"),
    ("starts", lambda v: v in STARTS, "one of " + ", ".join(STARTS)),
)


@dataclass(frozen=True)
class TrainConfig:
    """Hyperparameters of one training run; the fields are checked on construction.

    ``algo`` one of "q", "sarsa", "double"; ``episodes`` (>= 1); ``alpha``
    learning rate (0 < alpha <= 1); ``gamma`` discount (0 <= gamma <= 1);
    ``epsilon`` initial exploration rate, multiplied by ``epsilon_decay``
    (0 < decay <= 1) after each episode down to ``epsilon_min`` (both in
    [0, 1]); ``max_steps`` step limit (None: 100 up to 16 states, 200 up to
    64, else 4 * rows * cols); ``slippery``; ``n_actions`` 4 or 8;
    ``rewards`` a :class:`qaccel.rewards.Rewards` (``rewards.wall`` the
    reward of a blocked move); ``seed`` the seed of the training run
    (0 <= seed < 2**32, numba's ``np.random.seed``); ``starts`` "fixed" (the
    map's start) or "random" (each episode at a uniformly drawn free cell).

    A field out of range raises :class:`qaccel.errors.FieldError` naming it
    (``qaccel train`` re-words it for its flag).
    """

    algo: str = "q"
    episodes: int = 10000
    alpha: float = ALPHA
    gamma: float = GAMMA
    epsilon: float = EPSILON0
    epsilon_decay: float = EPSILON_DECAY
    epsilon_min: float = EPSILON_MIN
    max_steps: int | None = None
    slippery: bool = False
    n_actions: int = 4
    rewards: Rewards = THESIS
    seed: int = 0
    starts: str = "fixed"

    def __post_init__(self):
        for name, ok, expected in _FIELD_CHECKS:
            value = getattr(self, name)
            if not ok(value):
                raise FieldError(name, value, expected)
        # numpy scalars become Python numbers, so that the config is JSON as it is (the run's log)
        for name in ("episodes", "max_steps", "n_actions", "seed"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, int(getattr(self, name)))
        for name in ("alpha", "gamma", "epsilon", "epsilon_decay", "epsilon_min"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def as_dict(self):
        return asdict(self)


@dataclass
class TrainResult:
    """What :func:`train` returns.

    ``q`` float64 (rows*cols, n_actions) in docs/spec.md section 3 column order;
    ``episode_rewards`` the return of each episode; ``avg_reward_per_1000``
    a list of ``(episode_count, average return)`` per block of 1000 episodes
    (a shorter last block is averaged over its own length), like thesis
    Fig 3.10; ``steps`` total environment steps; ``seconds`` wall time of the
    training loop (compilation included on a first run); ``config`` the
    :class:`TrainConfig` with ``max_steps`` resolved.
    """

    q: np.ndarray
    episode_rewards: np.ndarray
    avg_reward_per_1000: list
    steps: int
    seconds: float
    config: TrainConfig = field(default=None)


# --- compiled helpers ------------------------------------------------------------------------------
# All tables live in one array ``q`` of shape (3, states, actions): q[0] is the Q-table (Q1 for Double
# Q), q[1] Double Q's Q2 and q[2] its behaviour table Q1 + Q2. Helpers take (q, table, state) rather than
# a table or a row: passing or choosing between array views costs a reference-count update per step,
# which slows these loops by half; an integer table index costs nothing.

Q1, Q2, QSUM = 0, 1, 2  # the tables in ``q``


@njit(cache=True)
def _greedy_random_tie(q, t, s):
    """argmax of ``q[t, s]``, a tie broken uniformly at random."""
    best = q[t, s, 0]
    count = 1
    choice = 0
    for a in range(1, q.shape[2]):
        v = q[t, s, a]
        if v > best:
            best = v
            count = 1
            choice = a
        elif v == best:
            count += 1
            if np.random.randint(count) == 0:  # reservoir sampling over the tied codes
                choice = a
    return choice


@njit(cache=True)
def _argmax(q, t, s):
    """argmax of ``q[t, s]``, the lowest code winning a tie (as np.argmax)."""
    choice = 0
    for a in range(1, q.shape[2]):
        if q[t, s, a] > q[t, s, choice]:
            choice = a
    return choice


@njit(cache=True)
def _row_max(q, t, s):
    """max of ``q[t, s]``."""
    m = q[t, s, 0]
    for a in range(1, q.shape[2]):
        if q[t, s, a] > m:
            m = q[t, s, a]
    return m


@njit(cache=True)
def _choose(q, t, s, epsilon):
    """epsilon-greedy action in state ``s`` on table ``t``."""
    if np.random.random() < epsilon:
        return np.random.randint(q.shape[2])
    return _greedy_random_tie(q, t, s)


@njit(cache=True)
def _executed(slip, action, slippery):
    """The executed action: ``action``, or a slip draw from ``slip[action]``."""
    if slippery:
        return slip[action, np.random.randint(3)]
    return action


@njit(cache=True)
def _seed(seed, reseed):
    if reseed:
        np.random.seed(seed)


# --- one step of each algorithm -----------------------------------------------------------------
# The same signature for all three: update the table(s) for the transition (s, a) -> (s2, r) and return
# the action to take next in s2, or NO_ACTION to let the driver choose it epsilon-greedily. ``done`` is
# "s2 is terminal": no bootstrap. A step cut by the step limit is not done and bootstraps.

NO_ACTION = -1


@njit(cache=True)
def _q_learning_step(q, s, a, r, s2, done, alpha, gamma, eps):
    """Q-learning: target r + gamma * max_a Q[s2, a]."""
    target = r
    if not done:
        target += gamma * _row_max(q, Q1, s2)
    q[Q1, s, a] += alpha * (target - q[Q1, s, a])
    return NO_ACTION


@njit(cache=True)
def _sarsa_step(q, s, a, r, s2, done, alpha, gamma, eps):
    """SARSA: choose the next action a2 epsilon-greedily now; target r + gamma * Q[s2, a2]; a2 is taken next."""
    target = r
    a2 = NO_ACTION
    if not done:
        a2 = _choose(q, Q1, s2, eps)
        target += gamma * q[Q1, s2, a2]
    q[Q1, s, a] += alpha * (target - q[Q1, s, a])
    return a2


@njit(cache=True)
def _double_q_step(q, s, a, r, s2, done, alpha, gamma, eps):
    """Double Q-learning: a fair coin picks the table to update (Q1 or Q2); its argmax at s2 is valued by
    the other. The behaviour table Q1 + Q2 is kept up to date."""
    upd = Q1 if np.random.random() < 0.5 else Q2
    other = Q2 if upd == Q1 else Q1
    target = r
    if not done:
        target += gamma * q[other, s2, _argmax(q, upd, s2)]
    q[upd, s, a] += alpha * (target - q[upd, s, a])
    q[QSUM, s, a] = q[Q1, s, a] + q[Q2, s, a]
    return NO_ACTION


# --- the driver: episodes, epsilon decay, returns ----------------------------------------------------

@njit(cache=True)
def _run_episodes(algo, next_state, reward, terminal, slip, slippery, start, starts, max_steps,
                  alpha, gamma, eps, decay, eps_min, episodes, seed, reseed, q, returns):
    """Run ``episodes`` episodes of ``algo`` (:data:`Q_LEARNING`, :data:`SARSA` or :data:`DOUBLE_Q`) on the
    tables ``q`` in place; the return of each episode goes to ``returns``. Each episode begins in
    ``start``, or when ``starts`` (the free states) is not empty in one of them drawn uniformly. Seeds
    numba's generator with ``seed`` when ``reseed``. Returns (steps, epsilon)."""
    _seed(seed, reseed)
    behaviour = QSUM if algo == DOUBLE_Q else Q1  # the table the epsilon-greedy choice reads
    steps = 0
    for ep in range(episodes):
        s = starts[np.random.randint(starts.shape[0])] if starts.shape[0] > 0 else start
        a = _choose(q, Q1, s, eps) if algo == SARSA else NO_ACTION  # SARSA picks its first action up front
        total = 0.0
        for _ in range(max_steps):
            if a == NO_ACTION:
                a = _choose(q, behaviour, s, eps)
            e = _executed(slip, a, slippery)
            s2 = next_state[s, e]
            r = reward[s, e]
            done = terminal[s2]
            if algo == Q_LEARNING:
                a = _q_learning_step(q, s, a, r, s2, done, alpha, gamma, eps)
            elif algo == SARSA:
                a = _sarsa_step(q, s, a, r, s2, done, alpha, gamma, eps)
            else:
                a = _double_q_step(q, s, a, r, s2, done, alpha, gamma, eps)
            total += r
            steps += 1
            s = s2
            if done:
                break
        returns[ep] = total
        eps = max(eps_min, eps * decay)
    return steps, eps


# --- entry points ------------------------------------------------------------------------------

def block_averages(returns, block=1000):
    """``[(episode_count, mean return of the block ending there), ...]`` per ``block`` episodes."""
    out = []
    for lo in range(0, len(returns), block):
        chunk = returns[lo:lo + block]
        out.append((lo + len(chunk), float(np.mean(chunk))))
    return out


def train(grid, cfg=TrainConfig(), progress=False):
    """Train on ``grid`` (a :class:`~qaccel.maps.GridMap`) with ``cfg``; returns a :class:`TrainResult`.

    ``progress`` shows a tqdm bar on stderr (training then runs in chunks of
    episodes; the result is the same as without the bar).
    """
    max_steps = default_max_steps(grid) if cfg.max_steps is None else cfg.max_steps
    cfg = replace(cfg, max_steps=max_steps)
    env = GridWorld(grid, cfg.n_actions, cfg.slippery, cfg.rewards, max_steps)
    q = np.zeros((3, env.n_states, env.n_actions))  # Q (or Q1), Q2, Q1 + Q2: see the compiled helpers
    returns = np.zeros(cfg.episodes)
    algo = ALGOS.index(cfg.algo)
    starts = env.free_states if cfg.starts == "random" else env.free_states[:0]  # empty: the fixed start

    def run_chunk(eps, lo, hi):
        return _run_episodes(algo, env.next_state, env.reward, env.terminal, env.slip, env.slippery,
                             env.start_state, starts, max_steps, cfg.alpha, cfg.gamma, eps, cfg.epsilon_decay,
                             cfg.epsilon_min, hi - lo, cfg.seed, lo == 0, q, returns[lo:hi])

    t0 = time.perf_counter()
    eps, steps = cfg.epsilon, 0
    if progress:
        chunk = max(1000, cfg.episodes // 100)
        with tqdm(total=cfg.episodes, unit="ep", desc=f"train {cfg.algo}", leave=False) as bar:
            for lo in range(0, cfg.episodes, chunk):
                hi = min(lo + chunk, cfg.episodes)
                n, eps = run_chunk(eps, lo, hi)
                steps += n
                bar.update(hi - lo)
    else:
        steps, eps = run_chunk(eps, 0, cfg.episodes)
    seconds = time.perf_counter() - t0
    q = (q[Q1] + q[Q2]) / 2 if cfg.algo == "double" else q[Q1].copy()
    return TrainResult(q=q, episode_rewards=returns, avg_reward_per_1000=block_averages(returns),
                       steps=int(steps), seconds=seconds, config=cfg)


def run_paths(npy_path):
    """The files of a run saved as ``npy_path``: a dict with keys npy (the Q-table; ``.npy`` is appended
    when missing, as numpy.save does), log (``.log.json``), curve (``.curve.png``) and path (``.path.png``)
    next to it."""
    npy = Path(npy_path)
    if npy.suffix != ".npy":
        npy = npy.with_name(npy.name + ".npy")
    stem = npy.with_suffix("")
    return {"npy": npy, "log": stem.with_name(stem.name + ".log.json"),
            "curve": stem.with_name(stem.name + ".curve.png"),
            "path": stem.with_name(stem.name + ".path.png")}


def run_log(grid, result):
    """The log of a training run (what ``Q.log.json`` holds): the map, the config, the block averages,
    the speed and the deterministic greedy rollout of the table."""
    cfg = result.config
    record = greedy_trace(grid, result.q, cfg.max_steps)[1]
    return {"map": grid.name, "rows": grid.rows, "cols": grid.cols, "start": list(grid.start),
            "config": cfg.as_dict(), "q_columns": "qaccel (docs/spec.md section 3 code order)",
            "avg_reward_per_1000": [[c, m] for c, m in result.avg_reward_per_1000],
            "steps": result.steps, "seconds": result.seconds,
            "steps_per_second": result.steps / result.seconds if result.seconds > 0 else None,
            "greedy_rollout": record}


def save_run(grid, result, npy_path, plots=True):
    """Write the outputs of a training run on ``grid`` (``result`` a :class:`TrainResult`): the Q-table to
    ``npy_path``, its log (:func:`run_log`) beside it, and unless ``plots`` is false the learning curve
    and the greedy path pictures (file names from :func:`run_paths`). Returns the log dict.

    A file that cannot be written raises :class:`qaccel.errors.UserError` naming it.
    """
    paths = run_paths(npy_path)
    log = run_log(grid, result)
    try:
        np.save(paths["npy"], result.q)
        paths["log"].write_text(json.dumps(log, indent=1) + "\n")
        if plots:
            learning_curve(result, paths["curve"])
            map_path(grid, result.q, paths["path"], result.config.max_steps)
    except OSError as err:
        raise UserError(f"cannot write {err.filename or paths['npy']}: {err.strerror or err}") from None
    return log
