"""Greedy paths from every cell (docs/spec.md section 11.4), written plainly: the model of ``qaccel paths``.

:func:`greedy_path` follows the section 6 greedy action of a table (argmax, the lowest code on a tie)
with deterministic moves (:func:`sw.model.move`) from one cell until the path lands on ``E``
(*reached*), on ``O``, on a cell it has already been on (a *loop*; a blocked move lands where it
stands) or has taken the step limit. :func:`episode` is one run of one episode from a cell
(:func:`sw.model.run` with a trace): what a backend's ``paths`` kind gives per start, running to the
step limit through a loop; :func:`path_of_episode` cuts the section 11.4 path out of it.
:func:`plan` gives every free cell's path beside its breadth-first shortest length.
"""

from dataclasses import dataclass

from qaccel.actions import action_set
from qaccel.maps import cell_name, shortest_lengths
from qaccel.tiles import Tile
from qaccel.word import greedy_actions
from sw.model import move, run

#: How a greedy path ends: on E, on O, on a cell it has been on, at the step limit.
OUTCOMES = ("reached", "obstacle", "loop", "limit")


@dataclass(frozen=True)
class GreedyPath:
    """One greedy path: ``cells`` the start and then every cell landed on, the failing one included
    ((a, b) tuples); ``outcome`` one of :data:`OUTCOMES`."""

    cells: tuple
    outcome: str

    @property
    def steps(self):
        """Steps taken."""
        return len(self.cells) - 1

    @property
    def length(self):
        """The number of steps when the path reached ``E``, else None."""
        return self.steps if self.outcome == "reached" else None

    def why(self):
        """Why a failed path failed, in words ("a loop at B1"); None for a path that reached E."""
        last = cell_name(*self.cells[-1])
        return {"reached": None, "obstacle": f"an obstacle at {last}", "loop": f"a loop at {last}",
                "limit": f"the step limit, {self.steps} steps"}[self.outcome]


def _ending(grid, cell, seen, steps, max_steps):
    """The outcome of a path that has just landed on ``cell`` after ``steps`` steps, having been on
    ``seen`` before; None while it goes on."""
    tile = int(grid.tiles[cell])
    if tile == Tile.E:
        return "reached"
    if tile == Tile.O:
        return "obstacle"
    if cell in seen:
        return "loop"
    return "limit" if steps == max_steps else None


def greedy_path(grid, q, start, max_steps):
    """The greedy path of table ``q`` (rows*cols x 4 or 8) on ``grid`` from the free cell ``start``
    (a, b) with the step limit ``max_steps`` (>= 1): a :class:`GreedyPath`."""
    return follow(grid, action_set(len(q[0])), greedy_actions(q), start, max_steps)


def follow(grid, acts, policy, start, max_steps):
    """:func:`greedy_path` with the action set ``acts`` and the greedy action of every state, ``policy``
    (:func:`qaccel.word.greedy_actions` of the table), given."""
    cells, seen = [tuple(start)], {tuple(start)}
    while True:
        a, b = cells[-1]
        cell = move(grid, acts, a, b, int(policy[grid.state(a, b)]))
        cells.append(cell)
        outcome = _ending(grid, cell, seen, len(cells) - 1, max_steps)
        if outcome:
            return GreedyPath(tuple(cells), outcome)
        seen.add(cell)


def episode(grid, q, start, max_steps):
    """One greedy episode of ``q`` from ``start`` (epsilon 0, no slip) with the step limit ``max_steps``:
    ``(record, cells)``, its section 5 :class:`~qaccel.record.Record` and the cells landed on, step by
    step: what a backend's ``paths`` kind gives per start (it runs through a loop to the step limit)."""
    trace = []
    record, = run(grid.with_start(tuple(start)), q, 1, max_steps, trace=trace)
    return record, [(t.a, t.b) for t in trace]


def path_of_episode(grid, start, cells, max_steps):
    """The section 11.4 :class:`GreedyPath` in an episode from ``start`` that landed on ``cells`` (an
    episode of :func:`episode`: it ends on E, on O or at ``max_steps``), cut at its first loop."""
    path, seen = [tuple(start)], {tuple(start)}
    for cell in cells:
        cell = tuple(cell)
        path.append(cell)
        outcome = _ending(grid, cell, seen, len(path) - 1, max_steps)
        if outcome:
            return GreedyPath(tuple(path), outcome)
        seen.add(cell)
    raise ValueError(f"an episode of {len(cells)} steps from {cell_name(*start)} that ends neither on E, on O "
                     f"nor at the step limit {max_steps}")


@dataclass(frozen=True)
class StartPath:
    """One start of :func:`plan`: its cell (a, b), its :class:`GreedyPath` and ``shortest`` (the
    breadth-first steps to the nearest E, None where none can be reached)."""

    cell: tuple
    path: GreedyPath
    shortest: int = None

    @property
    def length(self):
        return self.path.length

    @property
    def optimal(self):
        """The path reaches E in exactly the shortest length."""
        return self.length is not None and self.length == self.shortest

    def as_json(self):
        """The docs/spec.md section 11.4 object of this start."""
        a, b = self.cell
        return {"cell": cell_name(a, b), "row": a, "col": b, "path": [cell_name(*c) for c in self.path.cells],
                "length": self.length, "shortest": self.shortest, "optimal": self.optimal}


@dataclass(frozen=True)
class PathPlan:
    """Every free cell's :class:`StartPath` in state order, and the step limit they had."""

    starts: tuple
    max_steps: int

    @property
    def reachable(self):
        """The starts from which E can be reached."""
        return [s for s in self.starts if s.shortest is not None]

    @property
    def optimal(self):
        return [s for s in self.starts if s.optimal]

    @property
    def failed(self):
        """The starts whose greedy path fails (E not reached)."""
        return [s for s in self.starts if s.length is None]

    @property
    def optimal_fraction(self):
        """Optimal starts / starts from which E can be reached; None when there are none."""
        reach = len(self.reachable)
        return len(self.optimal) / reach if reach else None


def default_max_steps(grid):
    """The step limit of ``qaccel paths`` when none is given: rows * cols."""
    return grid.rows * grid.cols


def plan(grid, q, max_steps=None, paths=None):
    """The :class:`PathPlan` of table ``q`` on ``grid``: every free cell in state order, its greedy path
    (:func:`greedy_path`, or ``paths``, one :class:`GreedyPath` per free cell in that order) and its
    shortest length over the table's action set. ``max_steps`` None: :func:`default_max_steps`."""
    max_steps = default_max_steps(grid) if max_steps is None else max_steps
    acts = action_set(len(q[0]))
    dist = shortest_lengths(grid, acts)
    starts = grid.free_cells()
    if paths is None:
        policy = greedy_actions(q)
        paths = [follow(grid, acts, policy, s, max_steps) for s in starts]
    if len(paths) != len(starts):
        raise ValueError(f"{len(paths)} paths for {len(starts)} free cells")
    out = tuple(StartPath(s, p, int(dist[s]) if dist[s] >= 0 else None) for s, p in zip(starts, paths))
    return PathPlan(out, max_steps)
