"""StartDraw: the cell an exploring-start draw names (docs/spec.md section 11.2)."""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.memmap import MemMap
from qaccel.tiles import FREE

# S and T, the free tiles, are the codes 0b(0)00 and 0b(0)01: the only ones whose bits above bit 0 are 0
assert sorted(int(t) for t in FREE) == [0, 1]


def is_free(tile):
    """1 when the tile code ``tile`` (2 bits, or 3 with walls) is free, ``S`` or ``T`` (:data:`qaccel.tiles.FREE`):
    the exploring starts' test of a drawn cell (docs/spec.md 11.2)."""
    return tile[1:] == 0


class StartDraw(wiring.Component):
    """Combinational: the cell (a, b) = (((r >> 16) * rows) >> 16, ((r & 0xFFFF) * cols) >> 16) of a
    PRNG draw ``r`` (:func:`qaccel.prng.start_cell`).

    ``rows`` and ``cols`` are constants of the design, so each product is a 16-bit value times a
    constant (shifts and adds after synthesis), and the results always lie inside the grid
    (a < rows, b < cols). A top with exploring starts reads the environment memory at (a, b) in
    the same cycle and, while the tile there is not free, advances the PRNG and draws again
    (at most 16 draws, then the fallback cell; the tops count the draws).

    Parameters
    ----------
    rows, cols : int
        Grid size.

    Members
    -------
    r : ``In(32)``
        The PRNG state drawn from (the new state, as for a step).
    a, b : ``Out(row_bits)``, ``Out(col_bits)``
        The drawn cell.
    """

    def __init__(self, rows, cols):
        self.rows, self.cols = rows, cols
        mm = MemMap(rows, cols)
        super().__init__({"r": In(32), "a": Out(mm.row_bits), "b": Out(mm.col_bits)})

    def elaborate(self, platform):
        m = Module()
        m.d.comb += [
            self.a.eq((self.r[16:32] * self.rows) >> 16),
            self.b.eq((self.r[0:16] * self.cols) >> 16),
        ]
        return m
