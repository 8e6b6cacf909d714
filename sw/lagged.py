"""The lagged fixed-point learning model: docs/spec.md section 9.8 (``--lag D``), written plainly.

Step k reads its row (the choice and Q[s][c]) from T(k - 1 - D) and the bootstrap row from
T(k - max(1, D)), where T(j) is the initial table with the values of steps 0 .. j written in step
order; its value v_k is written into (s, c). For D = 0 that is section 9.2, and
:func:`learn_lagged` is :func:`sw.learn.learn`. The oracle of a pipelined learner that does not
wait for its own updates; Q-learning only.
"""

import numpy as np

from qaccel.actions import action_set
from qaccel.learnconfig import next_epsilon, policy_words, update_value
from qaccel.maps.starts import episode_start
from qaccel.prng import explores, random_action, xorshift32
from qaccel.record import Record
from qaccel.tiles import Tile

from .learn import LearnResult, LearnStep, greedy_choice, initial_table, learn
from .model import executed_action, move


class LaggedTable:
    """The tables a lagged step reads: ``row`` = T(k - 1 - D) and ``boot`` = T(k - max(1, D)) at step
    k, and ``final`` = T(k - 1), each advanced by :meth:`begin_step` from the writes in flight."""

    def __init__(self, q, lag):
        self.lag = lag
        self.row = [list(r) for r in q]
        self.boot = [list(r) for r in q]
        self.final = [list(r) for r in q]
        self.writes = []  # (state, action, value) of every step, in step order

    def begin_step(self, k):
        """Make ``row`` T(k - 1 - D) and ``boot`` T(k - max(1, D)) (one new write each, if any)."""
        for table, j in ((self.row, k - 1 - self.lag), (self.boot, k - max(1, self.lag))):
            if 0 <= j < len(self.writes):
                s, c, v = self.writes[j]
                table[s][c] = v

    def write(self, s, c, v):
        self.writes.append((s, c, v))
        self.final[s][c] = v


def learn_lagged(grid, cfg, q_init=None, lag=0, trace=None):
    """Learn on ``grid`` under ``cfg`` with updates that lag ``lag`` steps (docs/spec.md section 9.8).

    ``lag`` 0 is :func:`sw.learn.learn`; ``lag`` > 0 needs ``cfg.algo == "q"`` (ValueError otherwise).
    ``trace`` as for :func:`sw.learn.learn` (each step's one update). Returns a :class:`LearnResult`.
    """
    if lag == 0:
        return learn(grid, cfg, q_init, trace)
    if lag < 0 or cfg.algo != "q":
        raise ValueError(f"lagged updates need lag >= 0 and Q-learning (got lag {lag}, algo {cfg.algo})")
    acts = action_set(cfg.n_actions)
    tables = LaggedTable(initial_table(grid, cfg, q_init), lag)
    reward = {Tile.E: cfg.r_goal, Tile.O: cfg.r_obstacle}
    x, e = cfg.seed, cfg.eps0
    records, saturated, k = [], False, 0
    for episode in range(cfg.episodes):
        x, (a, b) = episode_start(x, grid, cfg.starts)
        s, steps = grid.state(a, b), 0
        while True:
            tables.begin_step(k)
            x = xorshift32(x)
            row = tables.row[s]
            c = random_action(x, acts.n) if explores(x, e) else greedy_choice(row, x, cfg.ties == "random")
            executed = executed_action(acts, c, x, cfg.slippery)
            before = (a, b)
            a, b = move(grid, acts, a, b, executed)
            steps += 1
            tile = Tile(int(grid.tiles[a, b]))
            s2 = grid.state(a, b)
            rho = cfg.r_wall if (a, b) == before else reward.get(tile, cfg.r_step)
            terminal = tile in (Tile.O, Tile.E)
            m = 0 if terminal else max(tables.boot[s2])
            v, clamped = update_value(row[c], rho, m, cfg)
            saturated = saturated or clamped
            tables.write(s, c, v)
            k += 1
            if trace is not None:
                trace.append(LearnStep(episode, steps, a, b, c, executed, tile, ((s, c, v),)))
            if terminal or steps == cfg.max_steps:
                records.append(Record.of(episode, tile, steps))
                e = next_epsilon(e, cfg)
                break
            s = s2
    table = np.array(tables.final, dtype=np.int64).reshape(grid.n_states, cfg.n_actions)
    return LearnResult(records, table, policy_words(table, cfg.q_bits), saturated, k, k)

