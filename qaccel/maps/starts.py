"""Exploring starts: the cell each episode begins at with ``--starts random`` (docs/spec.md section 11.2)."""

from ..prng import START_DRAWS, start_cell, xorshift32
from ..tiles import FREE

#: ``--starts`` values: the map's one start, or a free cell drawn each episode.
STARTS = ("fixed", "random")


def exploring_start(x, grid):
    """``(x, (a, b), draws)``: the PRNG state after drawing an episode's start from state ``x`` on
    ``grid``, the start, and the number of draws taken (1..16). The PRNG advances once per draw; a
    drawn cell that is not free is drawn again, at most :data:`~qaccel.prng.START_DRAWS` times, then
    the first free cell in state order stands in."""
    for draw in range(1, START_DRAWS + 1):
        x = xorshift32(x)
        a, b = start_cell(x, grid.rows, grid.cols)
        if int(grid.tiles[a, b]) in FREE:
            return x, (a, b), draw
    return x, grid.first_free(), START_DRAWS


def episode_start(x, grid, starts):
    """``(x, (a, b))``: where an episode begins under ``starts`` ("fixed": the map's start, the PRNG
    untouched; "random": :func:`exploring_start`)."""
    if starts == "fixed":
        return x, grid.start
    x, cell, _ = exploring_start(x, grid)
    return x, cell
