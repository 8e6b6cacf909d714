"""Cell names and breadth-first shortest lengths (docs/spec.md section 11.4)."""

from collections import deque

import numpy as np

from ..actions import ACTIONS4
from ..errors import UserError
from ..tiles import FREE, Tile


def row_letters(a):
    """Row ``a`` (from 0) as letters, like a spreadsheet's columns: 0 A, 25 Z, 26 AA, 27 AB."""
    out = ""
    n = a + 1
    while n:
        n, rem = divmod(n - 1, 26)
        out = chr(ord("A") + rem) + out
    return out


def cell_name(a, b):
    """The name of cell (a, b): its row as letters, its column from 1 (docs/spec.md section 11.4)."""
    return f"{row_letters(a)}{b + 1}"


def parse_cell_name(text):
    """(a, b) of a cell name such as ``E8`` or ``AA1``; :class:`UserError` if it is not one."""
    head = text.rstrip("0123456789")
    tail = text[len(head):]
    if not head or not head.isalpha() or not head.isupper() or not tail or int(tail) < 1:
        raise UserError(f"{text!r}: expected a cell name such as A1 or E8 (row letters, column from 1)")
    a = 0
    for ch in head:
        a = a * 26 + (ord(ch) - ord("A") + 1)
    return a - 1, int(tail) - 1


def shortest_lengths(grid, acts):
    """The breadth-first distance of every cell to the nearest ``E`` over the moves of ``acts``
    (docs/spec.md section 11.4): an int array (rows, cols), -1 where no ``E`` can be reached (and on
    ``O`` and ``W``; 0 on ``E``). Moves are symmetric, so one search backwards from every ``E``."""
    tiles = grid.tiles
    rows, cols = tiles.shape
    dist = np.full((rows, cols), -1, dtype=np.int64)
    todo = deque()
    for a, b in zip(*np.nonzero(tiles == Tile.E)):
        dist[a, b] = 0
        todo.append((int(a), int(b)))
    free = np.isin(tiles, FREE)
    while todo:
        a, b = todo.popleft()
        for da, db in acts.deltas:
            pa, pb = a - da, b - db  # a free cell that moves onto (a, b) with this action
            if 0 <= pa < rows and 0 <= pb < cols and free[pa, pb] and dist[pa, pb] < 0:
                dist[pa, pb] = dist[a, b] + 1
                todo.append((pa, pb))
    return dist


def reachable(tiles, start):
    """The set of cells reachable from ``start`` by 4-neighbour moves that enter no ``O`` or ``W``
    (an ``E`` ends the episode, so nothing is reached through it)."""
    rows, cols = tiles.shape
    seen = {start}
    todo = deque([start])
    while todo:
        a, b = todo.popleft()
        if tiles[a, b] == Tile.E:
            continue
        for da, db in ACTIONS4.deltas:
            n = (a + da, b + db)
            if 0 <= n[0] < rows and 0 <= n[1] < cols and n not in seen and tiles[n] not in (Tile.O, Tile.W):
                seen.add(n)
                todo.append(n)
    return seen
