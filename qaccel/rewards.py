"""Rewards of a transition by the tile it lands on, and the named presets (docs/spec.md sections 4 and 9).

A contract module: the software trainer (``sw.train``, through ``sw.env``),
on-chip learning and the command line (``--rewards PRESET``,
``--reward-step/-obstacle/-goal``) all take their rewards from here, and
the CLI can list the presets without importing the software half (``sw``).
"""

import math
from dataclasses import dataclass, fields

from .errors import FieldError
from .tiles import Tile


@dataclass(frozen=True)
class Rewards:
    """Reward of a transition by the tile it lands on: ``goal`` on E, ``obstacle`` on O, else ``step``;
    ``wall`` for a blocked move (docs/spec.md section 11.1; None: ``step``, the rule for a bump).

    Each value must be a finite number; otherwise :class:`~qaccel.errors.FieldError`
    names the field as ``rewards.step``, ``rewards.obstacle`` or ``rewards.goal``.
    Python ints and floats are kept as given; other numbers (numpy scalars) become floats.
    """

    step: float = 0.0
    obstacle: float = 0.0
    goal: float = 1.0
    wall: float = None

    def __post_init__(self):
        if self.wall is None:
            object.__setattr__(self, "wall", self.step)
        for f in fields(self):
            value = getattr(self, f.name)
            try:
                finite = not isinstance(value, bool) and math.isfinite(value)
            except TypeError:  # not a number at all
                finite = False
            if not finite:
                raise FieldError(f"rewards.{f.name}", value, "a finite number")
            if type(value) not in (int, float):  # a numpy scalar, say: a Python float, for JSON
                object.__setattr__(self, f.name, float(value))

    def of_move(self, tile, blocked):
        """The reward of a move that lands on ``tile``, or was ``blocked`` (a wall or the grid's edge)."""
        return self.wall if blocked else self.of_tile(tile)

    def of_tile(self, tile):
        """The reward for landing on ``tile`` (a :class:`~qaccel.tiles.Tile` code)."""
        if tile == Tile.E:
            return self.goal
        if tile == Tile.O:
            return self.obstacle
        return self.step


#: The thesis / FrozenLake rewards: 1 at the goal, 0 otherwise.
THESIS = Rewards(step=0, obstacle=0, goal=1)
#: The warehouse pick-and-place robot article (8x8 grid): -1 per step, -20 for a rack, +100 at the packaging area.
WAREHOUSE = Rewards(step=-1, obstacle=-20, goal=100)
#: The autonomous indoor navigation report (Gazebo/ROS): -1 per step, -5 for hitting an obstacle (the robot
#: stays: a wall, or an O cell), +1000 at the goal.
INDOOR = Rewards(step=-1, obstacle=-5, goal=1000, wall=-5)
#: The presets by their ``--rewards`` name.
PRESETS = {"thesis": THESIS, "warehouse": WAREHOUSE, "indoor": INDOOR}
