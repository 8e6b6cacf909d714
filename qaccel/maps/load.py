"""``--map NAME_OR_FILE``: a built-in map, a text map, a Moving AI map or a ROS map, by content
(docs/spec.md sections 2 and 11.5), with ``--goal``, ``--start`` and their metre and scenario forms."""

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from . import movingai, ros
from .builtin import BUILTIN
from .grid import finish, parse_text


@dataclass(frozen=True)
class MapOptions:
    """How to read a map beyond its file: ``start`` and ``goals`` (row, column), ``random_starts``
    (no start needed), and for the robotics formats ``cell_size`` (metres), ``goal_xy`` and
    ``start_xy`` (metres, ROS), ``scen`` and ``scen_index`` (Moving AI)."""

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


def _only(opts, fmt, *names):
    for name in names:
        value = getattr(opts, name)
        if value not in (None, ()):
            flag = "--" + name.replace("_", "-")
            raise UserError(f"{flag}: only for {fmt} maps (docs/spec.md section 11.5)")


def load_map(spec, start=None, opts=None):
    """The :class:`~qaccel.maps.grid.GridMap` of ``--map spec`` with ``--start start`` and the
    rest of ``opts`` (:class:`MapOptions`)."""
    opts = MapOptions(start=start) if opts is None else opts
    start = opts.start if start is None else start
    goals = list(opts.goals)
    if spec in BUILTIN:
        _only(opts, "ROS or Moving AI", "cell_size", "goal_xy", "start_xy", "scen")
        tiles = parse_text("\n".join(BUILTIN[spec]), spec)
    elif ros.is_ros(spec) and Path(spec).exists():
        _only(opts, "Moving AI", "scen")
        rmap = ros.read(spec, opts.cell_size)
        tiles = rmap.tiles
        goals += [rmap.cell_of_xy(x, y, "--goal-xy") for x, y in opts.goal_xy]
        if opts.start_xy is not None:
            if start is not None:
                raise UserError("--start and --start-xy: give one of them")
            start = rmap.cell_of_xy(*opts.start_xy, "--start-xy")
    else:
        text = _read_text(spec)
        if movingai.is_movingai(text):
            _only(opts, "ROS", "cell_size", "goal_xy", "start_xy")
            tiles = movingai.read_map(text, spec)
            if opts.scen is not None:
                if start is not None:
                    raise UserError("--start and --scen: the scenario gives the start; give one of them")
                start, goal = movingai.read_scen(opts.scen, opts.scen_index or 0, *tiles.shape)
                goals.append(goal)
        else:
            _only(opts, "ROS or Moving AI", "cell_size", "goal_xy", "start_xy", "scen")
            tiles = parse_text(text, spec)
    return finish(tiles, spec, start, tuple(goals), opts.random_starts)
