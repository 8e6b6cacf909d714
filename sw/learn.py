"""The fixed-point learning model: docs/spec.md section 9, written plainly.

It is the oracle every on-chip learning backend is compared against: the
records, the final Q-table, the policy memory and the saturation flag must
equal what :func:`learn` gives, bit for bit. Keep it simple rather than fast:
it follows docs/spec.md section 9.2 step by step, on Python's exact integers.
"""

from dataclasses import dataclass, replace

import numpy as np

from qaccel.actions import action_set
from qaccel.learnconfig import next_epsilon, policy_words, update_value
from qaccel.maps.starts import episode_start
from qaccel.prng import agent_seed, explores, random_action, tie_index, xorshift32
from qaccel.record import Record
from qaccel.tiles import Tile

from .model import executed_action, move


@dataclass(frozen=True)
class LearnStep:
    """One step of a learning trace.

    ``episode``; ``step`` the steps taken in this episode after this one
    (1-based); ``a, b`` the position after the move; ``chosen`` the action c
    whose entry is updated; ``executed`` the action moved (after the slip);
    ``tile`` the tile under the agent; ``updates`` the updates applied during
    this step, in order, as ``(state, action, new_value)`` (for SARSA the
    pending update of the previous step, applied at step 2, comes first).
    """

    episode: int
    step: int
    a: int
    b: int
    chosen: int
    executed: int
    tile: Tile
    updates: tuple


@dataclass
class LearnResult:
    """What a learning run gives.

    ``records`` the docs/spec.md section 5 :class:`~qaccel.record.Record` of every
    episode; ``q`` the final table, int64 (rows*cols, n_actions), software
    state order s = a * cols + b; ``policy`` the docs/spec.md section 9.3 policy word
    of every state; ``saturated`` True if any update clamped; ``updates`` the
    number of updates applied; ``steps`` the steps taken; ``ecc`` the ECC status of a hardware
    run with a memory code (docs/spec.md section 10.3; None otherwise).
    """

    records: list
    q: np.ndarray
    policy: list
    saturated: bool
    updates: int
    steps: int
    ecc: dict = None


def greedy_choice(row, r, random_ties=False):
    """The greedy action of a Q row: the lowest code at the maximum (docs/spec.md section 9.2), or with
    ``random_ties`` the j-th of the k maximal codes, j = :func:`qaccel.prng.tie_index` (r, k) (section 11.3)."""
    best = max(row)
    if not random_ties:
        return row.index(best)
    tied = [a for a, v in enumerate(row) if v == best]
    return tied[tie_index(r, len(tied))]


def initial_table(grid, cfg, q_init=None):
    """The starting table as lists of Python ints: all zero, or ``q_init`` (integers, already quantised)."""
    if q_init is None:
        return [[0] * cfg.n_actions for _ in range(grid.n_states)]
    q_init = np.asarray(q_init)
    if q_init.shape != (grid.n_states, cfg.n_actions):
        raise ValueError(f"q_init has shape {q_init.shape}; expected {(grid.n_states, cfg.n_actions)}")
    return [[int(v) for v in row] for row in q_init]


def learn(grid, cfg, q_init=None, trace=None):
    """Learn on ``grid`` under ``cfg`` (a :class:`qaccel.learnconfig.LearnConfig`).

    ``q_init`` is the starting table of W-bit integers at F
    (:func:`qaccel.learnconfig.quantise_table`), or None for all zero. If
    ``trace`` is a list, one :class:`LearnStep` per step is appended to it.
    Returns a :class:`LearnResult`.
    """
    if cfg.algo == "double":
        raise ValueError("sw.learn.learn: --algo double is sw.double.learn_double (docs/spec.md 9.10)")
    acts = action_set(cfg.n_actions)
    q = initial_table(grid, cfg, q_init)
    random_ties = cfg.ties == "random"
    sarsa = cfg.algo == "sarsa"
    reward = {Tile.E: cfg.r_goal, Tile.O: cfg.r_obstacle}
    x = cfg.seed
    e = cfg.eps0
    records = []
    saturated = False
    n_updates = 0
    n_steps = 0

    for episode in range(cfg.episodes):
        x, (a, b) = episode_start(x, grid, cfg.starts)  # an exploring start advances the PRNG (section 11.2)
        s = grid.state(a, b)
        steps = 0
        pending = None  # SARSA: (state, action, rho) of the previous step's update
        while True:
            applied = []

            def apply(state, action, rho, m):
                nonlocal saturated, n_updates
                new, clamped = update_value(q[state][action], rho, m, cfg)
                q[state][action] = new
                saturated = saturated or clamped
                n_updates += 1
                applied.append((state, action, new))

            # The PRNG advances first; r is its new state.
            x = xorshift32(x)
            # 1. Choose c on the table as it is now.
            if explores(x, e):
                c = random_action(x, acts.n)
            else:
                c = greedy_choice(q[s], x, random_ties)
            # 2. SARSA: the previous step's update, with m = Q[s][c] read before it is applied.
            if pending is not None:
                ps, pc, prho = pending
                pending = None
                apply(ps, pc, prho, q[s][c])
            # 3. Execute c, or its slip neighbour; a target outside the grid is a bump.
            executed = executed_action(acts, c, x, cfg.slippery)
            before = (a, b)
            a, b = move(grid, acts, a, b, executed)
            blocked = (a, b) == before  # a wall or the grid's edge (section 11.1)
            steps += 1
            tile = Tile(int(grid.tiles[a, b]))
            s2 = grid.state(a, b)
            # 4. Reward by the tile landed on; R_W for a blocked move.
            rho = cfg.r_wall if blocked else reward.get(tile, cfg.r_step)
            # 5. Update (s, c), the chosen action.
            terminal = tile in (Tile.O, Tile.E)
            cut = steps == cfg.max_steps
            if terminal:
                apply(s, c, rho, 0)
            elif not sarsa or cut:
                apply(s, c, rho, max(q[s2]))  # read before this update is written (s2 may be s)
            else:
                pending = (s, c, rho)
            if trace is not None:
                trace.append(LearnStep(episode, steps, a, b, c, executed, tile, tuple(applied)))
            # 6. End of episode: the record, then the epsilon decay.
            if terminal or cut:
                records.append(Record.of(episode, tile, steps))
                e = next_epsilon(e, cfg)
                break
            s = s2
        n_steps += steps

    table = np.array(q, dtype=np.int64).reshape(grid.n_states, cfg.n_actions)
    return LearnResult(records, table, policy_words(table, cfg.q_bits), saturated, n_updates, n_steps)


def learn_runs(grid, cfg, q_init=None, first=0, last=1):
    """Runs ``first`` .. ``last - 1`` of an eight-learner job (docs/spec.md section 9.7): run j is
    :func:`learn` seeded :func:`qaccel.prng.agent_seed` (cfg.seed, j), from ``q_init``, its records
    carrying j as ``agent``. Returns the list of their :class:`LearnResult`, run order."""
    results = []
    for j in range(first, last):
        res = learn(grid, replace(cfg, seed=agent_seed(cfg.seed, j)), q_init=q_init)
        res.records = [replace(r, agent=j) for r in res.records]
        results.append(res)
    return results


def learn_settings(grid, settings, q_init=None):
    """The model of an eight-learner job with per-run settings (docs/spec.md section 9.7): run j is
    :func:`learn` of ``settings[j]`` (a LearnConfig, its seed as given) from ``q_init``, its records
    carrying j as ``agent``. Returns the list of their :class:`LearnResult`, run order."""
    results = []
    for j, cfg in enumerate(settings):
        res = learn(grid, cfg, q_init=q_init)
        res.records = [replace(r, agent=j) for r in res.records]
        results.append(res)
    return results


def learn_eight(grid, cfg, agents, q_init=None, runs=None):
    """The model of an ``agents``-learner job of ``runs`` runs (default ``agents``; docs/spec.md
    section 9.7): ``runs`` independent runs, :func:`learn_runs` 0 .. runs - 1."""
    return learn_runs(grid, cfg, q_init, 0, agents if runs is None else runs)
