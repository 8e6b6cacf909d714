"""The software reference model: docs/spec.md sections 4-7, written plainly.

It is the oracle every gateware, Verilog and netlist backend is compared
against, record for record. Keep it simple rather than fast.
"""

from dataclasses import dataclass

from qaccel.actions import action_set
from qaccel.maps.starts import episode_start
from qaccel.record import Record
from qaccel.prng import explores, random_action, slip_draw, xorshift32
from qaccel.tiles import Tile
from qaccel.word import greedy_actions


@dataclass(frozen=True)
class Step:
    """One step of a trace: where the agent is after it and what it did."""

    episode: int
    step: int       # steps taken in this episode, after this one (1-based)
    a: int
    b: int
    action: int     # the executed action (after epsilon and slip)
    tile: Tile      # the tile under the agent after the move
    chosen: int     # the action before the slip (the policy's, or epsilon's random one); != action: a slip


def executed_action(acts, chosen, r, slippery):
    """The action moved: ``chosen``, or its slip neighbour for this step's draw ``r`` (docs/spec.md section 7)."""
    if slippery:
        k = slip_draw(r)
        if k == 1:
            return acts.ccw(chosen)
        if k == 2:
            return acts.cw(chosen)
    return chosen


def move(grid, acts, a, b, action):
    """The position after ``action`` from (a, b): the target, or (a, b) itself when the move is
    blocked, by the grid's edge (a bump, docs/spec.md section 4) or a wall (section 11.1). Every
    action moves, so a move was blocked exactly when the position is unchanged."""
    da, db = acts.deltas[action]
    ta, tb = a + da, b + db
    if 0 <= ta < grid.rows and 0 <= tb < grid.cols and grid.tiles[ta, tb] != Tile.W:
        return ta, tb
    return a, b


def run(grid, q, episodes, max_steps, epsilon=0, seed=1, slippery=False, trace=None, starts="fixed"):
    """Roll out ``episodes`` episodes of the greedy policy of ``q`` on ``grid``.

    ``q`` is a Q-table (rows*cols, 4 or 8) in docs/spec.md section 3 code order; ``epsilon`` a
    16-bit threshold; ``seed`` the non-zero xorshift32 seed; ``slippery`` the
    docs/spec.md section 7 slip; ``starts`` "fixed" (``grid.start``) or "random" (exploring starts,
    section 11.2). Returns the list of :class:`qaccel.record.Record` (docs/spec.md section 5). If
    ``trace`` is a list, one :class:`Step` per step is appended to it.
    """
    acts = action_set(len(q[0]))
    policy = greedy_actions(q)
    x = seed
    records = []
    for episode in range(episodes):
        x, (a, b) = episode_start(x, grid, starts)
        steps = 0
        while True:
            x = xorshift32(x)
            action = int(policy[grid.state(a, b)])
            if explores(x, epsilon):
                action = random_action(x, acts.n)
            chosen, action = action, executed_action(acts, action, x, slippery)
            a, b = move(grid, acts, a, b, action)
            steps += 1
            tile = Tile(int(grid.tiles[a, b]))
            if trace is not None:
                trace.append(Step(episode, steps, a, b, action, tile, chosen))
            if tile == Tile.O or tile == Tile.E or steps == max_steps:
                records.append(Record.of(episode, tile, steps))
                break
    return records
