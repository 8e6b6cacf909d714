"""Shared test settings and helpers."""

import heapq
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# CI draws the same examples every run (reproducible failures); local runs explore new ones.
settings.register_profile("ci", deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture
def thesis_q():
    """The thesis Fig 3.9 Q-table in docs/spec.md section 3 column order."""
    from qaccel.qtable import from_gymnasium
    from qaccel.thesis import FIG_3_9_GYM
    return from_gymnasium(FIG_3_9_GYM)


def q_for_actions(grid, n_actions, actions):
    """A Q-table whose greedy action in every state is ``actions`` (an int or a per-state list)."""
    q = np.zeros((grid.n_states, n_actions))
    acts = np.broadcast_to(np.asarray(actions), (grid.n_states,))
    q[np.arange(grid.n_states), acts] = 1.0
    return q


def random_q(grid, n_actions, seed):
    """A Q-table of standard normal values (no ties), seeded."""
    return np.random.default_rng(seed).normal(size=(grid.n_states, n_actions))


def exact_success(P, policy, start, horizon):
    """Probability, computed from a Gymnasium-format P, that ``policy`` reaches reward 1 within ``horizon`` steps."""
    n = len(P)
    v = np.zeros(n)
    for _ in range(horizon):
        v = np.array([sum(p * (r > 0 if t else v[s2]) for p, s2, r, t in P[s][policy[s]])
                      for s in range(n)])
    return v[start]


def eight_schedule(passes, cells, algo="q"):
    """docs/spec.md section 9.7 by hand: ``(cycles, runs of each learner)`` of a job whose run j takes
    ``passes[j]`` passes (steps and bubbles). With eight runs: cycles = max_k (8 N_k + k) + 4 for
    Q-learning (the last record is taken after the last pass), max_k (8 (N_k + B_k) + k) + 3 for
    SARSA (the last pass is a bubble). With more, each run is followed by a drain of ``cells``
    passes; learner k's pass i leaves stage 7 in cycle 8 i + k + 9; the run that ends first takes
    the next waiting run, which starts right after its drain; ``done`` comes two cycles after the
    last drain pass of the last learner."""
    if len(passes) == 8:
        return max(8 * n + k for k, n in enumerate(passes)) + (4 if algo == "q" else 3), [[k] for k in range(8)]
    heap, taken, nxt, finals = [], [[] for _ in range(8)], 0, []
    for k in range(8):
        heapq.heappush(heap, (8 * (passes[k] - 1) + k, k, passes[k] - 1))
        taken[k].append(k)
    nxt = 8
    while heap:
        _, k, last = heapq.heappop(heap)
        if nxt < len(passes):
            last += cells + passes[nxt]
            taken[k].append(nxt)
            nxt += 1
            heapq.heappush(heap, (8 * last + k, k, last))
        else:
            finals.append(8 * (last + cells) + k + 11)
    return max(finals), taken


def eight_bubbles(grid, cfg, trace):
    """A SARSA run's passes without a step or a draw on the eight-learner top (docs/spec.md section 9.7),
    from its model ``trace``: with exploring starts only the one after the last episode (a draw pass
    applies an episode's last update); otherwise one per episode end but the last whose update is owed
    on the start row, and the one after the last. 0 for Q-learning."""
    if cfg.algo == "q":
        return 0
    if cfg.starts == "random":
        return 1
    from qaccel.tiles import Tile

    start, pos, ends = tuple(grid.start), tuple(grid.start), []
    for t in trace:
        if t.tile in (Tile.O, Tile.E) or t.step == cfg.max_steps:
            ends.append(pos == start)
            pos = start
        else:
            pos = (t.a, t.b)
    return sum(ends[:-1]) + 1


def status(argv):
    """The exit status of ``qaccel`` with ``argv`` (main's return value, or a SystemExit's code)."""
    from qaccel.cli import main

    try:
        return main(argv)
    except SystemExit as e:
        return e.code


def serial(fn, args_list, scheduler=None, progress=True, label="tasks", **kw):
    """A plain loop in place of the Dask executor (``qaccel.runs.executor.run_tasks``'s signature)."""
    return [fn(a) for a in args_list]
