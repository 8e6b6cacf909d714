"""Moving AI benchmark maps and scenarios (docs/spec.md section 11.5).

A map file is ``type octile``, ``height H``, ``width W``, ``map`` and H lines of W
characters; ``.``, ``G`` and ``S`` are free, ``@``, ``O``, ``T`` and ``W`` walls (the letters
mean other things than in a qaccel text map). A scenario file is ``version 1`` and then one
problem a line: bucket, map, width, height, start x, start y, goal x, goal y, optimal length
(x the column).
"""

import re

import numpy as np

from ..errors import UserError
from ..tiles import Tile
from .grid import check_cell, check_size

FREE_CHARS, WALL_CHARS = ".GS", "@OTW"
#: The header's keys, in their order (lines 1 to 4).
HEADER = ("type", "height", "width", "map")


def is_movingai(text):
    """True when ``text`` is meant as a Moving AI map: its first line is ``type octile``, or starts with
    another header key (a map whose header is wrong, which :func:`read_map` then names). No text map
    starts so: its lines hold only tile letters."""
    first = text.split("\n", 1)[0].split()
    return bool(first) and first[0] in HEADER


def _header(lines, name, lineno, key):
    if lineno > len(lines):
        raise UserError(f"{name}: line {lineno}: missing; expected '{key}'")
    words = lines[lineno - 1].split()
    if key in ("type", "map"):
        want = ["type", "octile"] if key == "type" else ["map"]
        if words != want:
            raise UserError(f"{name}: line {lineno}: {lines[lineno - 1]!r}; expected {' '.join(want)!r}")
        return None
    if len(words) != 2 or words[0] != key or not re.fullmatch(r"[0-9]+", words[1]):
        raise UserError(f"{name}: line {lineno}: {lines[lineno - 1]!r}; expected '{key} N' (a whole number)")
    return int(words[1])


def _row(line, name, lineno, width):
    """The tiles of one grid line."""
    if len(line) != width:
        raise UserError(f"{name}: line {lineno}: {len(line)} characters; expected width {width}")
    row = np.empty(width, dtype=np.uint8)
    for b, ch in enumerate(line):
        if ch in FREE_CHARS:
            row[b] = Tile.T
        elif ch in WALL_CHARS:
            row[b] = Tile.W
        else:
            raise UserError(f"{name}: line {lineno}, column {b + 1}: unknown character {ch!r}; "
                            f"expected one of . G S (free) or @ O T W (wall)")
    return row


def read_map(text, name):
    """The tile array (``T`` and ``W``) of a Moving AI map; :class:`UserError` naming ``name`` and
    the line for a bad header, an unknown character, a row of the wrong length or too few or too
    many rows."""
    lines = text.splitlines()
    _header(lines, name, 1, "type")
    height = _header(lines, name, 2, "height")
    width = _header(lines, name, 3, "width")
    _header(lines, name, 4, "map")
    check_size(height, width, name)
    grid = lines[4:]
    while len(grid) > height and not grid[-1].strip():
        grid.pop()  # blank lines at the end of the file
    if len(grid) > height:
        raise UserError(f"{name}: line {4 + height + 1}: a grid line beyond height {height}; "
                        f"expected {height} grid lines after 'map'")
    tiles = np.empty((height, width), dtype=np.uint8)
    for a, line in enumerate(grid):
        tiles[a] = _row(line, name, a + 5, width)
    if len(grid) < height:
        raise UserError(f"{name}: line {4 + len(grid) + 1}: missing; the file ends after {len(grid)} grid "
                        f"lines, expected height {height}")
    return tiles


def _problem(path, index):
    """``(line number, fields)`` of problem ``index`` of the scenario file ``path``."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"--scen {path}: cannot read the scenario file: {err}") from None
    if not lines or lines[0].split() not in (["version", "1"], ["version", "1.0"]):
        raise UserError(f"{path}: line 1: expected 'version 1'")
    problems = [(n, line) for n, line in enumerate(lines[1:], 2) if line.strip()]
    if not 0 <= index < len(problems):
        have = f"(0..{len(problems) - 1})" if problems else "(none)"
        raise UserError(f"--scen-index {index}: {path} has {len(problems)} problems {have}")
    lineno, line = problems[index]
    fields = line.split("\t") if "\t" in line else line.split()
    if len(fields) != 9:
        raise UserError(f"{path}: line {lineno}: {len(fields)} fields; expected 9 (bucket, map, width, height, "
                        f"start x, start y, goal x, goal y, optimal length)")
    return lineno, fields


def read_scen(path, index, rows, cols, tiles=None):
    """``(start, goal)`` as (row, column) of problem ``index`` (from 0) of the scenario file ``path``
    for a ``rows`` x ``cols`` map (and, given its ``tiles``, each checked to be free); :class:`UserError`
    naming the file and line otherwise."""
    lineno, fields = _problem(path, index)
    try:
        width, height, sx, sy, gx, gy = (int(f) for f in fields[2:8])
        float(fields[8])
    except ValueError:
        raise UserError(f"{path}: line {lineno}: expected whole numbers for width, height and the "
                        f"coordinates, and a number for the optimal length") from None
    if (height, width) != (rows, cols):
        raise UserError(f"{path}: line {lineno}: the problem is for a {width}x{height} (width x height) map; "
                        f"the map is {cols}x{rows}")
    cells = ((sy, sx), (gy, gx))
    if tiles is not None:
        for cell, what in zip(cells, ("start", "goal")):
            check_cell(tiles, cell, f"{path}: line {lineno}", what)
    return cells
