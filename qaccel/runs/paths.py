"""The greedy path from every free cell (``qaccel paths``, docs/spec.md section 11.4) on a backend,
checked against the model.

The model's paths are :func:`sw.paths.plan` (the section 11.4 definition, stopping at a loop). A
hardware backend's ``paths`` kind runs one episode per start to the step limit (it does not stop at a
loop) and gives ``(record, cells)`` per start; :func:`paths_job` compares each with the model's
episode from that start (:meth:`qaccel.backends.model.ModelBackend.paths`): the record (so the
outcome and the length) always, the cells landed on where the backend traced them. A difference is
the result's ``difference``, naming the first start that differs; the command exits 1 with it.
"""

from dataclasses import dataclass

from sw.paths import default_max_steps, path_of_episode, plan

from qaccel.backends.registry import backend as get_backend
from qaccel.errors import UserError
from qaccel.maps import cell_name
from qaccel.pack import pack
from qaccel.runconfig import RunConfig

__all__ = ["PathsResult", "check_goal", "first_path_difference", "paths_job"]


@dataclass
class PathsResult:
    """``plan`` the :class:`sw.paths.PathPlan` (the model's section 11.4 paths), ``backend`` the backend
    that ran, ``checked`` whether its episodes were compared with the model's and ``difference`` the
    first difference (None: equal)."""

    plan: object
    backend: str
    checked: bool = False
    difference: str = None

    def as_json(self):
        """The object of ``qaccel paths --json`` (docs/spec.md section 11.4)."""
        return {"starts": [s.as_json() for s in self.plan.starts], "optimal_fraction": self.plan.optimal_fraction,
                "backend": self.backend}


def _cells_difference(name, got, want):
    """A sentence naming the first step where the traced cells ``got`` differ from ``want``, or None."""
    got = [tuple(int(x) for x in c) for c in got]
    for k, (g, w) in enumerate(zip(got, want)):
        if g != w:
            return f"start {name}, step {k + 1}: backend landed on {cell_name(*g)}, model on {cell_name(*w)}"
    if len(got) != len(want):
        return f"start {name}: backend traced {len(got)} steps, model takes {len(want)}"
    return None


def first_path_difference(starts, got, want):
    """A sentence naming the first start whose ``(record, cells)`` in ``got`` (a backend's) differs from
    ``want`` (the model's): the record, then the cells where ``got`` traced them; or None."""
    for start, (grec, gcells), (wrec, wcells) in zip(starts, got, want):
        name = cell_name(*start)
        if grec != wrec:
            return f"start {name}: backend gave {grec.as_dict()}, model gives {wrec.as_dict()}"
        diff = None if gcells is None else _cells_difference(name, gcells, wcells)
        if diff:
            return diff
    if len(got) != len(want):
        return f"backend gave {len(got)} paths, model gives {len(want)} (one per free cell)"
    return None


def check_goal(grid, result):
    """:class:`~qaccel.errors.UserError` (exit 2) when no free cell of ``grid`` can reach an ``E``."""
    if not result.reachable:
        raise UserError(f"--map {grid.name}: no free cell can reach a goal (E); qaccel paths needs a map where "
                        "one can (docs/spec.md section 11.4)")


def paths_job(backend, grid, q, max_steps=None, check=True, require_goal=True, **options):
    """``qaccel paths``: the :class:`PathsResult` of table ``q`` on ``grid`` with the step limit
    ``max_steps`` (None: rows * cols). On a hardware ``backend`` every free cell runs in one simulation
    (``options`` go to it; ``image`` the packed ``pack(grid, q)``, packed here if not given) and, unless
    ``check`` is False, is compared with the model. ``require_goal``: a map from which no free cell can
    reach E is exit 2 (checked before anything runs)."""
    b = get_backend(backend, "paths")
    b.check("paths", grid)
    max_steps = default_max_steps(grid) if max_steps is None else max_steps
    run = RunConfig.make(1, max_steps)
    result = plan(grid, q, run.max_steps)
    if require_goal:
        check_goal(grid, result)
    if backend == "model":
        return PathsResult(result, backend)
    starts = grid.free_cells()
    image = options.pop("image", None) or pack(grid, q)
    got = b.paths(grid, image, run, starts, **options)
    if not check:
        return PathsResult(result, backend)
    want = get_backend("model", "paths").paths(grid, None, run, starts, q=q)
    diff = first_path_difference(starts, got, want)
    if diff is None:  # the model's episodes, cut at their first loop, are the section 11.4 paths
        derived = [path_of_episode(grid, s, cells, run.max_steps) for s, (_, cells) in zip(starts, want)]
        if derived != [s.path for s in result.starts]:
            raise RuntimeError("the model's episodes and its greedy paths disagree (sw/paths.py)")
    return PathsResult(result, backend, checked=True, difference=diff)
