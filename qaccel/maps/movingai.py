"""Moving AI benchmark maps and scenarios (docs/spec.md section 11.5).

A map file is ``type octile``, ``height H``, ``width W``, ``map`` and H lines of W
characters; ``.``, ``G`` and ``S`` are free, ``@``, ``O``, ``T`` and ``W`` walls (the letters
mean other things than in a qaccel text map). A scenario file is ``version 1`` and then one
problem a line: bucket, map, width, height, start x, start y, goal x, goal y, optimal length
(x the column).
"""

import numpy as np

from ..errors import UserError
from ..tiles import Tile
from .grid import check_size

FREE_CHARS, WALL_CHARS = ".GS", "@OTW"


def is_movingai(text):
    """True when ``text`` is a Moving AI map: its first line is ``type octile``."""
    first = text.split("\n", 1)[0].strip()
    return first == "type octile"


def _header(lines, name, lineno, key):
    if lineno > len(lines):
        raise UserError(f"{name}: line {lineno}: missing; expected '{key}'")
    words = lines[lineno - 1].split()
    if key == "map":
        if words != ["map"]:
            raise UserError(f"{name}: line {lineno}: {lines[lineno - 1]!r}; expected 'map'")
        return None
    if len(words) != 2 or words[0] != key or not words[1].isdigit():
        raise UserError(f"{name}: line {lineno}: {lines[lineno - 1]!r}; expected '{key} N' (a whole number)")
    return int(words[1])


def read_map(text, name):
    """The tile array (``T`` and ``W``) of a Moving AI map; :class:`UserError` naming ``name`` and
    the line for a bad header, an unknown character, a row of the wrong length or too few or too
    many rows."""
    lines = text.splitlines()
    height = _header(lines, name, 2, "height")
    width = _header(lines, name, 3, "width")
    _header(lines, name, 4, "map")
    check_size(height, width, name)
    grid = lines[4:]
    while grid and not grid[-1].strip():
        grid.pop()  # a newline at the end of the file
    if len(grid) != height:
        raise UserError(f"{name}: {len(grid)} grid lines after 'map'; expected height {height}")
    tiles = np.empty((height, width), dtype=np.uint8)
    for a, line in enumerate(grid):
        lineno = a + 5
        line = line.rstrip("\r")
        if len(line) != width:
            raise UserError(f"{name}: line {lineno}: {len(line)} characters; expected width {width}")
        for b, ch in enumerate(line):
            if ch in FREE_CHARS:
                tiles[a, b] = Tile.T
            elif ch in WALL_CHARS:
                tiles[a, b] = Tile.W
            else:
                raise UserError(f"{name}: line {lineno}, column {b + 1}: unknown character {ch!r}; "
                                f"expected one of . G S (free) or @ O T W (wall)")
    return tiles


def read_scen(path, index, rows, cols):
    """``(start, goal)`` as (row, column) of problem ``index`` (from 0) of the scenario file ``path``
    for a ``rows`` x ``cols`` map; :class:`UserError` naming the file and line otherwise."""
    try:
        lines = open(path).read().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"--scen {path}: cannot read the scenario file: {err}") from None
    if not lines or lines[0].split() not in (["version", "1"], ["version", "1.0"]):
        raise UserError(f"{path}: line 1: expected 'version 1'")
    problems = [(n, line) for n, line in enumerate(lines[1:], 2) if line.strip()]
    if not 0 <= index < len(problems):
        raise UserError(f"--scen-index {index}: {path} has {len(problems)} problems (0..{len(problems) - 1})")
    lineno, line = problems[index]
    fields = line.split("\t") if "\t" in line else line.split()
    if len(fields) != 9:
        raise UserError(f"{path}: line {lineno}: {len(fields)} fields; expected 9 (bucket, map, width, height, "
                        f"start x, start y, goal x, goal y, optimal length)")
    try:
        width, height, sx, sy, gx, gy = (int(f) for f in fields[2:8])
        float(fields[8])
    except ValueError:
        raise UserError(f"{path}: line {lineno}: expected whole numbers for width, height and the "
                        f"coordinates, and a number for the optimal length") from None
    if (height, width) != (rows, cols):
        raise UserError(f"{path}: line {lineno}: the problem is for a {width}x{height} (width x height) map; "
                        f"the map is {cols}x{rows}")
    return (sy, sx), (gy, gx)
