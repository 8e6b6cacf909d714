"""``--map NAME_OR_FILE``: a built-in map, a text map, a Moving AI map or a ROS map, by content
(docs/spec.md sections 2 and 11.5), with ``--goal``, ``--start`` and their metre and scenario forms."""

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from . import movingai, ros
from .builtin import BUILTIN
from .grid import check_cell, finish, parse_text

#: The options that fit one map format only: MapOptions field -> the format.
ONLY = {"cell_size": "ROS", "goal_xy": "ROS", "start_xy": "ROS", "scen": "Moving AI", "scen_index": "Moving AI"}


@dataclass(frozen=True)
class MapOptions:
    """How to read a map beyond its file: ``start`` and ``goals`` (row, column), ``random_starts``
    (no start needed), and for the robotics formats ``cell_size`` (metres), ``goal_xy`` and
    ``start_xy`` (metres, ROS), ``scen`` and ``scen_index`` (Moving AI; None: problem 0)."""

    start: tuple = None
    goals: tuple = ()
    random_starts: bool = False
    cell_size: float = None
    goal_xy: tuple = ()
    start_xy: tuple = None
    scen: str = None
    scen_index: int = None
    extra: dict = field(default_factory=dict)


def build_name(spec):
    """The folder name under ``build/`` for ``--map spec``: the built-in name or the file's stem."""
    p = Path(spec)
    return p.stem if p.suffix else p.name


def _read_text(spec):
    path = Path(spec)
    try:
        exists = path.exists()
    except (OSError, ValueError):  # e.g. a NUL byte or an over-long name
        exists = False
    if not exists:
        raise UserError(f"--map {spec}: no such built-in map or file "
                        f"(built-in maps: {', '.join(BUILTIN)})")
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{spec}: cannot read the map file: {err}") from None


def _only(opts, fmt, spec):
    """:class:`UserError` naming the first option of ``opts`` that does not fit a ``fmt`` map."""
    for name, wants in ONLY.items():
        if wants != fmt and getattr(opts, name) not in (None, ()):
            flag = "--" + name.replace("_", "-")
            raise UserError(f"{flag}: only for {wants} maps; {spec} is a {fmt} map (docs/spec.md section 11.5)")


def _ros(spec, opts, start):
    """The tiles, extra goals and start of a ROS map."""
    rmap = ros.read(spec, opts.cell_size)
    goals = []
    for x, y in opts.goal_xy:
        where = f"--goal-xy {x:g},{y:g}"
        goals.append(check_cell(rmap.tiles, rmap.cell_of_xy(x, y, "--goal-xy"), where, "goal"))
    if opts.start_xy is not None:
        if start is not None:
            raise UserError("--start and --start-xy: give one of them")
        x, y = opts.start_xy
        start = check_cell(rmap.tiles, rmap.cell_of_xy(x, y, "--start-xy"), f"--start-xy {x:g},{y:g}")
    return rmap.tiles, goals, start


def _movingai(spec, text, opts, start):
    """The tiles, extra goals and start of a Moving AI map (with its scenario)."""
    tiles = movingai.read_map(text, spec)
    if opts.scen is None:
        if opts.scen_index is not None:
            raise UserError("--scen-index: only with --scen FILE")
        return tiles, [], start
    if start is not None:
        raise UserError("--start and --scen: the scenario gives the start; give one of them")
    index = 0 if opts.scen_index is None else opts.scen_index
    start, goal = movingai.read_scen(opts.scen, index, *tiles.shape, tiles=tiles)
    return tiles, [goal], start


def load_map(spec, start=None, opts=None):
    """The :class:`~qaccel.maps.grid.GridMap` of ``--map spec`` with ``--start start`` and the
    rest of ``opts`` (:class:`MapOptions`); :class:`UserError` naming the file, line or flag."""
    opts = MapOptions(start=start) if opts is None else opts
    start = opts.start if start is None else start
    goals = list(opts.goals)
    if spec in BUILTIN:
        _only(opts, "text", spec)
        tiles = parse_text("\n".join(BUILTIN[spec]), spec)
    elif ros.is_ros(spec) and Path(spec).exists():
        _only(opts, "ROS", spec)
        tiles, more, start = _ros(spec, opts, start)
        goals += more
    else:
        text = _read_text(spec)
        if movingai.is_movingai(text):
            _only(opts, "Moving AI", spec)
            tiles, more, start = _movingai(spec, text, opts, start)
            goals += more
        else:
            _only(opts, "text", spec)
            tiles = parse_text(text, spec)
    for goal in opts.goals:  # --goal A,B (the other goals were checked where they were read)
        check_cell(tiles, goal, f"--goal {goal[0]},{goal[1]}", "goal")
    if opts.start is not None:
        check_cell(tiles, opts.start, f"--start {opts.start[0]},{opts.start[1]}")
    return finish(tiles, spec, start, tuple(goals), opts.random_starts)
