"""The flow's path-planning section (docs/spec.md section 11.4) in ``report.json``, ``report.md`` and
``metrics.json``: :class:`PathPlanning` (filled by :func:`planning_of` from a
:class:`qaccel.runs.paths.PathsResult`), :func:`paths_markdown`, :func:`paths_metrics`."""

from dataclasses import dataclass

from qaccel.maps import cell_name

#: The most failing (or not optimal) starts ``report.md`` names one by one.
NAMED = 20


@dataclass
class PathPlanning:
    """The greedy path of the flow's table from every free cell, on ``backend`` with the step limit
    ``max_steps``: ``starts`` free cells, ``reachable`` of them can reach E, ``optimal`` of those take a
    shortest path (``optimal_fraction`` = optimal / reachable, None when none can), ``failed`` paths do
    not reach E; ``failing`` and ``longer`` (reach E, but not by a shortest path) name those starts in
    state order. ``json`` and ``picture`` are the files under the flow's folder."""

    backend: str
    max_steps: int
    starts: int
    reachable: int
    optimal: int
    failed: int
    optimal_fraction: float | None
    failing: list
    longer: list
    json: str
    picture: str
    seconds: float


def planning_of(result, json_name, picture, seconds):
    """The :class:`PathPlanning` of a :class:`qaccel.runs.paths.PathsResult` written to ``json_name`` and
    drawn in ``picture``, which took ``seconds``."""
    plan = result.plan
    return PathPlanning(
        backend=result.backend, max_steps=plan.max_steps, starts=len(plan.starts), reachable=len(plan.reachable),
        optimal=len(plan.optimal), failed=len(plan.failed), optimal_fraction=plan.optimal_fraction,
        failing=[cell_name(*s.cell) for s in plan.failed],
        longer=[cell_name(*s.cell) for s in plan.starts if s.length is not None and not s.optimal],
        json=json_name, picture=picture, seconds=seconds)


def _names(cells):
    more = f" and {len(cells) - NAMED} more" if len(cells) > NAMED else ""
    return ", ".join(cells[:NAMED]) + more


def paths_markdown(p):
    """``report.md``'s section "Path planning" (no lines when the step did not run)."""
    if p is None:
        return []
    if p.optimal_fraction is None:
        head = f"No free cell can reach a goal: there is no optimal fraction. All {p.starts} paths fail."
    else:
        head = (f"**Optimal fraction {p.optimal_fraction:.4f}**: {p.optimal} of the {p.reachable} starts from "
                f"which E can be reached take a shortest path (breadth-first); {p.failed} of the {p.starts} "
                "paths fail.")
    out = ["## Path planning", "",
           "The greedy path of the flow's table from every free cell (docs/spec.md section 11.4, `qaccel paths`; "
           f"the {p.backend} backend, step limit {p.max_steps}): argmax actions, deterministic moves, until E, an "
           "obstacle, a loop or the step limit.", "", head, ""]
    if p.failing:
        out += [f"Failing starts: {_names(p.failing)}.", ""]
    if p.longer:
        out += [f"Reaching E, but not by a shortest path: {_names(p.longer)}.", ""]
    return out + [f"Every start's path, length and shortest length: `{p.json}`. Left: the greedy actions, the "
                  "starts that are not optimal outlined; right: each path's length minus the shortest, failed "
                  "paths in their own colour.", "", f"![greedy paths]({p.picture})", ""]


def paths_metrics(p):
    """``qaccel__paths__*`` of a :class:`PathPlanning`."""
    return {"qaccel__paths__optimal_fraction": p.optimal_fraction, "qaccel__paths__starts": p.starts,
            "qaccel__paths__reachable": p.reachable, "qaccel__paths__failed": p.failed}
