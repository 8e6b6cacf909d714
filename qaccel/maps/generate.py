"""Random maps for tests and benchmarks."""

import numpy as np

from ..tiles import Tile
from .cells import reachable
from .grid import MAX_SIDE, GridMap


def random_map(rows, cols, rng, obstacle_density=0.2, n_goals=1, obstacle=Tile.O, attempts=None):
    """A random map with a 4-neighbour path from S to an E.

    ``rng`` is a ``numpy.random.Generator``. The start and goals are placed on
    distinct cells (a 1x1 map cannot hold both, so rows * cols >= 2), obstacles
    (``obstacle``: ``Tile.O``, or ``Tile.W`` for walls) are drawn with
    ``obstacle_density`` and redrawn until a path exists: at most ``attempts``
    draws (None: no limit), after which it returns None.
    """
    if not (1 <= rows <= MAX_SIDE and 1 <= cols <= MAX_SIDE and rows * cols >= 1 + n_goals):
        raise ValueError(f"random_map: bad size {rows}x{cols} for {n_goals} goal(s)")
    draws = 0
    while attempts is None or draws < attempts:
        draws += 1
        tiles = np.where(rng.random((rows, cols)) < obstacle_density, obstacle, Tile.T).astype(np.uint8)
        cells = rng.permutation(rows * cols)[: 1 + n_goals]
        start = divmod(int(cells[0]), cols)
        tiles[start] = Tile.S
        for c in cells[1:]:
            tiles[divmod(int(c), cols)] = Tile.E
        if any(tiles[c] == Tile.E for c in reachable(tiles, start)):
            return GridMap(tiles, start, f"random{rows}x{cols}")
    return None
