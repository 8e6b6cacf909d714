"""The validated grid of a run, and the text map format (docs/spec.md sections 2 and 11.1).

A :class:`GridMap` holds the tile codes as a ``(rows, cols)`` numpy array of
:class:`~qaccel.tiles.Tile` values and the start position ``(a, b)``. Every
map format (text here, Moving AI and ROS in their own modules) ends in
:func:`finish`, which applies ``--goal`` and ``--start`` and checks the rules
all formats share.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from ..tiles import FREE, LETTERS, Tile, tile_bits

#: The largest side of a map in any format (docs/spec.md section 11.1): 256 x 256 = 65,536 states.
MAX_SIDE = 256
#: The largest side the thesis's sizes reach (Table 3.1), and the simulators below Verilator.
THESIS_MAX_SIDE = 32


@dataclass(frozen=True, eq=False)
class GridMap:
    """A validated grid.

    ``tiles[a, b]`` is the tile code at row ``a``, column ``b``; ``start`` is
    ``(a, b)`` (with exploring starts and no start given: the first free cell, the hardware's
    fallback, docs/spec.md section 11.2); ``name`` is the built-in name or the file path.
    """

    tiles: np.ndarray
    start: tuple
    name: str = "map"

    @property
    def rows(self):
        return self.tiles.shape[0]

    @property
    def cols(self):
        return self.tiles.shape[1]

    @property
    def n_states(self):
        return self.rows * self.cols

    @property
    def has_walls(self):
        """True when the map has a ``W`` (its tile codes are 3 bits wide, docs/spec.md section 11.1)."""
        return bool(np.any(self.tiles == Tile.W))

    @property
    def tile_bits(self):
        """The environment memory's word width for this map: 2, or 3 with walls."""
        return tile_bits(self.tiles)

    def state(self, a, b):
        """Software state index s = a * cols + b."""
        return a * self.cols + b

    def is_free(self, a, b):
        """True when (a, b) is a cell an agent may stand on (``S`` or ``T``)."""
        return int(self.tiles[a, b]) in FREE

    def free_cells(self):
        """The free cells ``(a, b)`` in state order."""
        return [(int(a), int(b)) for a, b in zip(*np.nonzero(np.isin(self.tiles, FREE)))]

    def first_free(self):
        """The first free cell in state order (the exploring starts' fallback), or None."""
        cells = self.free_cells()
        return cells[0] if cells else None

    def letters(self):
        """The map as thesis letters, one string per row."""
        return ["".join(Tile(int(c)).name for c in row) for row in self.tiles]

    def with_start(self, start):
        """A copy with another start; ``start`` is validated like ``--start``."""
        return GridMap(self.tiles, check_cell(self.tiles, start, self.name, "start"), self.name)

    def __eq__(self, other):
        return (isinstance(other, GridMap) and self.start == other.start
                and np.array_equal(self.tiles, other.tiles))


def check_cell(tiles, cell, where, what="start"):
    """``cell`` as ``(a, b)`` of ints if it may be a ``what`` (start: S or T; goal: S, T or E),
    else :class:`UserError` naming ``where``."""
    rows, cols = tiles.shape
    a, b = cell
    if not (0 <= a < rows and 0 <= b < cols):
        raise UserError(f"{where}: {what} ({a},{b}) is outside the {rows}x{cols} grid")
    t = Tile(int(tiles[a, b]))
    bad = {Tile.O: "an obstacle", Tile.E: "the goal", Tile.W: "a wall"}
    if t == Tile.W or (what == "start" and t in bad):
        expected = "a start (S) or free tile (T)" if what == "start" else "a free cell"
        raise UserError(f"{where}: {what} ({a},{b}) is on {bad[t]} ({t.name}); expected {expected}")
    return (int(a), int(b))


def finish(tiles, name, start=None, goals=(), random_starts=False):
    """The :class:`GridMap` of ``tiles`` (any format) with ``goals`` made ``E`` and the start
    chosen: ``start``, else the map's one ``S``; with ``random_starts`` no start is needed (the
    first free cell then stands in, docs/spec.md section 11.2). Raises :class:`UserError` naming
    ``name`` for a goal or start that may not be one, no goal, or no or several starts."""
    tiles = np.array(tiles, dtype=np.uint8)
    for goal in goals:
        a, b = check_cell(tiles, goal, name, "goal")
        tiles[a, b] = Tile.E
    if not np.any(tiles == Tile.E):
        raise UserError(f"{name}: the map has no goal; expected at least one E (or G), or give --goal A,B")
    if start is not None:
        return GridMap(tiles, check_cell(tiles, start, name), name)
    starts = [(int(a), int(b)) for a, b in zip(*np.nonzero(tiles == Tile.S))]
    if len(starts) > 1:
        where = ", ".join(f"({a},{b})" for a, b in starts)
        raise UserError(f"{name}: the map has {len(starts)} starts at {where}; expected exactly one S")
    if starts:
        return GridMap(tiles, starts[0], name)
    if not random_starts:
        raise UserError(f"{name}: the map has no start; expected exactly one S, or give --start A,B "
                        f"(or --starts random)")
    grid = GridMap(tiles, (0, 0), name)
    first = grid.first_free()
    if first is None:
        raise UserError(f"{name}: the map has no free cell (S or T) to start from")
    return GridMap(tiles, first, name)


def check_size(rows, cols, name):
    """:class:`UserError` unless 1 <= rows, cols <= :data:`MAX_SIDE`."""
    if not (1 <= rows <= MAX_SIDE and 1 <= cols <= MAX_SIDE):
        raise UserError(f"{name}: the map is {rows}x{cols}; at most {MAX_SIDE}x{MAX_SIDE} is supported "
                        f"(1 to {MAX_SIDE} rows and columns)")


def parse_text(text, name="map"):
    """The tile array of a text map (docs/spec.md section 2): one row per line, thesis or
    FrozenLake letters or ``W``; blank and ``#`` lines skipped. :class:`UserError` naming
    ``name`` and the line for an unknown letter, rows of different lengths or a bad size."""
    rows = []  # (line number, letters)
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.rstrip()
        if not line or line.lstrip().startswith("#"):
            continue
        for col, ch in enumerate(line):
            if ch not in LETTERS:
                raise UserError(f"{name}: line {lineno}, column {col + 1}: unknown tile {ch!r}; "
                                f"expected one of S T O E W (or FrozenLake's F H G)")
        rows.append((lineno, line))
    if not rows:
        raise UserError(f"{name}: the map is empty; expected 1 to {MAX_SIDE} rows of tile letters")
    width = len(rows[0][1])
    for lineno, line in rows:
        if len(line) != width:
            raise UserError(f"{name}: line {lineno}: row has {len(line)} cells, expected {width} "
                            f"like the first row (rows must all be the same length)")
    check_size(len(rows), width, name)
    return np.array([[int(LETTERS[c]) for c in line] for _, line in rows], dtype=np.uint8)


def parse_map(text, name="map", start=None, goals=(), random_starts=False):
    """Parse map text (docs/spec.md sections 2 and 11.1) into a :class:`GridMap`.

    ``start``, if given, overrides the ``S`` tile and makes it optional; ``goals`` become ``E``;
    ``random_starts`` makes the start optional. Raises :class:`UserError` naming ``name`` and the
    line for any defect.
    """
    return finish(parse_text(text, name), name, start, goals, random_starts)


def parse_start(text, flag="--start"):
    """Parse ``--start A,B`` (or ``--goal A,B``) into ``(a, b)``."""
    try:
        a, b = (int(x) for x in text.split(","))
    except ValueError:
        raise UserError(f"{flag} {text!r}: expected two integers A,B (row, column)") from None
    return (a, b)
