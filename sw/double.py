"""Double Q-learning in fixed point: docs/spec.md section 9.10, written plainly.

The oracle of ``qaccel learn --algo double`` (:class:`gateware.learn.double.DoubleQLearner` on every
hardware backend is compared with it). Two tables QA and QB; each step chooses epsilon-greedily on
QA[s] + QB[s], takes bit 18 of the step's draw r to pick the table it updates (0: QA, 1: QB), and
updates that table A at (s, c) with m = QB'[s'][argmax_a A[s'][a]] (B' the other table; 0 at a
terminal tile), by :func:`qaccel.learnconfig.update_value` -- section 9.2's arithmetic. The rest
(the PRNG, the slip, the move, the rewards, the records, the epsilon schedule) is :func:`sw.learn.learn`'s.
"""

from dataclasses import dataclass

import numpy as np

from qaccel.actions import action_set
from qaccel.learnconfig import DOUBLE_TABLE_BIT, next_epsilon, update_value
from qaccel.maps.starts import episode_start
from qaccel.prng import explores, random_action, xorshift32
from qaccel.record import Record
from qaccel.tiles import Tile
from qaccel.word import pack_word

from .learn import LearnResult, LearnStep, greedy_choice, initial_table
from .model import executed_action, move


def table_choice(r):
    """Which table a step with draw ``r`` updates: 0 (QA) or 1 (QB), bit
    :data:`~qaccel.learnconfig.DOUBLE_TABLE_BIT` of ``r``."""
    return (r >> DOUBLE_TABLE_BIT) & 1


@dataclass(frozen=True)
class DoubleStep(LearnStep):
    """A :class:`sw.learn.LearnStep` of a double run; ``table`` 0 when QA was updated, 1 for QB
    (``updates`` holds that one update as ``(state, action, new_value)``)."""

    table: int = 0


@dataclass
class DoubleResult(LearnResult):
    """A :class:`sw.learn.LearnResult` whose ``q`` is the mean table (QA + QB) >> 1 and ``policy``
    the section 9.10 words (from the sum); ``q_a`` and ``q_b`` the two tables (int64, state order)."""

    q_a: np.ndarray = None
    q_b: np.ndarray = None


def mean_table(q_a, q_b):
    """The combined table of docs/spec.md 9.10: (QA + QB) >> 1 (floor), always within W bits."""
    return (np.asarray(q_a, dtype=np.int64) + np.asarray(q_b, dtype=np.int64)) >> 1


def double_policy_words(q_a, q_b, q_bits):
    """The policy word of every state (docs/spec.md 9.10): action argmax_a (QA + QB)[s][a], lowest code on
    a tie, value max_a (QA + QB)[s][a] >> 1, packed as section 9.3 with V = W."""
    words = []
    for ra, rb in zip(q_a, q_b):
        sums = [int(x) + int(y) for x, y in zip(ra, rb)]
        best = max(sums)
        words.append(pack_word(sums.index(best), best >> 1, q_bits))
    return words


def learn_double(grid, cfg, q_init=None, trace=None):
    """Double Q-learning on ``grid`` under ``cfg`` (a LearnConfig with ``algo`` "double").

    ``q_init`` (W-bit integers at F, or None for zero) is the start of both tables. If ``trace`` is a
    list, one :class:`DoubleStep` per step is appended. Returns a :class:`DoubleResult`.
    """
    acts = action_set(cfg.n_actions)
    tables = (initial_table(grid, cfg, q_init), initial_table(grid, cfg, q_init))
    reward = {Tile.E: cfg.r_goal, Tile.O: cfg.r_obstacle}
    x, e = cfg.seed, cfg.eps0
    records, saturated, n_steps = [], False, 0

    for episode in range(cfg.episodes):
        x, (a, b) = episode_start(x, grid, cfg.starts)
        s = grid.state(a, b)
        steps = 0
        while True:
            x = xorshift32(x)
            qa, qb = tables
            sums = [va + vb for va, vb in zip(qa[s], qb[s])]   # W + 1 bits
            c = random_action(x, acts.n) if explores(x, e) else greedy_choice(sums, x)
            executed = executed_action(acts, c, x, cfg.slippery)
            before = (a, b)
            a, b = move(grid, acts, a, b, executed)
            blocked = (a, b) == before
            steps += 1
            tile = Tile(int(grid.tiles[a, b]))
            s2 = grid.state(a, b)
            rho = cfg.r_wall if blocked else reward.get(tile, cfg.r_step)
            which = table_choice(x)
            upd, other = tables[which], tables[1 - which]
            terminal = tile in (Tile.O, Tile.E)
            m = 0 if terminal else other[s2][greedy_choice(upd[s2], x)]   # read before the write (s2 may be s)
            new, clamped = update_value(upd[s][c], rho, m, cfg)
            upd[s][c] = new
            saturated = saturated or clamped
            if trace is not None:
                trace.append(DoubleStep(episode, steps, a, b, c, executed, tile, ((s, c, new),), which))
            if terminal or steps == cfg.max_steps:
                records.append(Record.of(episode, tile, steps))
                e = next_epsilon(e, cfg)
                break
            s = s2
        n_steps += steps

    shape = (grid.n_states, cfg.n_actions)
    q_a, q_b = (np.array(t, dtype=np.int64).reshape(shape) for t in tables)
    return DoubleResult(records, mean_table(q_a, q_b), double_policy_words(q_a, q_b, cfg.q_bits), saturated,
                        n_steps, n_steps, q_a=q_a, q_b=q_b)
