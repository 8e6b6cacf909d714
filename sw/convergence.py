"""Convergence of a learning run (docs/spec.md section 12.1), measured on its tables at checkpoints.

A run of N episodes is looked at every K episodes: checkpoint k (1..N/K) is the table after episode
k*K, which is the final table of the same run cut to k*K episodes (the PRNG and the epsilon schedule
do not depend on N, so the first k*K episodes of both runs are the same). Checkpoint 0 is the
starting table. Two measures:

- :func:`policy_convergence`: the first checkpoint from which on the fraction of optimal starts
  (section 11.4, :func:`sw.paths.plan`) is at least a given fraction at every checkpoint;
- :func:`value_convergence`: the first checkpoint from which on every change of the table since the
  checkpoint before (its largest |Q change|) is below a tolerance.

Both are an episode count (k*K), or None when never reached. :func:`convergence` runs the checkpoints
with any learner of the backends' signature and gives both, with the numbers they came from.
"""

from dataclasses import dataclass, replace

import numpy as np

from qaccel.errors import UserError
from qaccel.runconfig import bits_for

from .lagged import learn_lagged
from .learn import initial_table
from .paths import plan


def checkpoints(episodes, every):
    """The checkpoint episodes K, 2K, ..., N of a run of ``episodes`` N looked at ``every`` K episodes.
    :class:`~qaccel.errors.UserError` unless 1 <= K and K divides N."""
    if every < 1 or episodes < 1 or episodes % every:
        raise UserError(f"--every {every}: expected a positive divisor of --episodes {episodes} "
                        f"(a checkpoint every K episodes, the last one after episode N)")
    return list(range(every, episodes + 1, every))


def checkpoint_config(cfg, k):
    """``cfg`` cut to its first ``k`` episodes, with the episode counter as wide as the whole run's
    (so a hardware backend builds one design for every checkpoint; the width does not change a run)."""
    return replace(cfg, episodes=k, episode_bits=max(cfg.episode_bits, bits_for(cfg.episodes)))


def tables_at(grid, cfg, every, q_init=None, learner=None):
    """The tables at checkpoints 0 (the starting table), 1, ..., N/K of ``cfg`` on ``grid``: a list of
    int64 arrays. ``learner(grid, cfg, q_init)`` returns a LearnResult and is run once per checkpoint,
    for k*K episodes (a hardware backend); None: the model (of ``cfg.lag``, docs/spec.md 9.8), one run of
    N episodes whose trace's writes, applied in order to the starting table, give every checkpoint's
    table (the same tables, faster)."""
    start = np.array(initial_table(grid, cfg, q_init), dtype=np.int64).reshape(grid.n_states, cfg.n_actions)
    ks = checkpoints(cfg.episodes, every)
    if learner is not None:
        return [start] + [np.asarray(learner(grid, checkpoint_config(cfg, k), q_init).q, dtype=np.int64)
                          for k in ks]
    trace = []
    final = learn_lagged(grid, cfg, q_init=q_init, lag=cfg.lag, trace=trace).q
    out, q, at = [start], start.copy(), 0
    for k in ks:
        while at < len(trace) and trace[at].episode < k:
            for state, action, value in trace[at].updates:
                q[state, action] = value
            at += 1
        out.append(q.copy())
    if not np.array_equal(out[-1], final):
        raise RuntimeError("the trace's updates do not give the run's final table")
    return out


def optimal_fractions(grid, tables, max_steps=None):
    """The fraction of optimal starts (section 11.4) of every table; ``max_steps`` the greedy paths'
    step limit (None: rows * cols)."""
    return [plan(grid, q, max_steps).optimal_fraction for q in tables]


def q_changes(tables):
    """The largest |Q change| from each table to the next, as integers: one fewer than the tables."""
    return [int(np.max(np.abs(b - a))) if a.size else 0 for a, b in zip(tables, tables[1:])]


def _first_holding(ok, at):
    """``at[i]`` of the first i from which ``ok`` holds to the end, None when it fails at the end."""
    first = None
    for i, good in enumerate(ok):
        if not good:
            first = None
        elif first is None:
            first = i
    return None if first is None else at[first]


def policy_convergence(fractions, episodes_at, optimal=1.0):
    """The first of ``episodes_at`` from which every later ``fractions`` entry (same length) is at
    least ``optimal``; None when the last one is not (a fraction None, no reachable start, never is)."""
    return _first_holding([f is not None and f >= optimal for f in fractions], episodes_at)


def value_convergence(changes, episodes_at, tol):
    """The first of ``episodes_at`` (checkpoints 1..) from which every ``changes`` entry (the change
    into that checkpoint from the one before, integers) is below ``tol`` (the same units); None when
    the last one is not."""
    return _first_holding([c < tol for c in changes], episodes_at)


@dataclass(frozen=True)
class Convergence:
    """The convergence of one run: ``policy`` and ``value`` the episodes (None: not reached);
    ``episodes_at`` the checkpoints 0, K, ..., N; ``optimal_fraction`` at each; ``q_change`` the
    largest |Q change| into checkpoints 1.. in reward units (integers / 2^F); ``final`` the last table."""

    policy: object
    value: object
    episodes_at: tuple
    optimal_fraction: tuple
    q_change: tuple
    final: np.ndarray

    def as_json(self):
        return {"policy": self.policy, "value": self.value, "optimal_fraction": list(self.optimal_fraction),
                "q_change": list(self.q_change)}


def convergence(grid, cfg, every, optimal=1.0, q_tol=0.01, q_init=None, learner=None, max_steps=None):
    """The :class:`Convergence` of the run ``cfg`` on ``grid`` from ``q_init``, looked at every ``every``
    episodes (:func:`tables_at`, ``learner`` as there); ``optimal`` the fraction of optimal starts and
    ``q_tol`` the |Q change| (reward units) that count as converged; ``max_steps`` the greedy paths'
    step limit (None: rows * cols)."""
    tables = tables_at(grid, cfg, every, q_init, learner)
    at = [0] + checkpoints(cfg.episodes, every)
    fractions = optimal_fractions(grid, tables, max_steps)
    changes = q_changes(tables)
    scale = 2.0 ** cfg.q_frac
    return Convergence(policy=policy_convergence(fractions, at, optimal),
                       value=value_convergence(changes, at[1:], q_tol * scale),
                       episodes_at=tuple(at), optimal_fraction=tuple(fractions),
                       q_change=tuple(c / scale for c in changes), final=tables[-1])
