"""Equality comparator (thesis section 3.5.1 (v), Table 4.3 "8-bit equality comparator")."""

from amaranth.hdl import Module
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out


class EqualityComparator(wiring.Component):
    """``eq = (a == b)``, purely combinational.

    The accelerator uses one for each test of docs/spec.md section 4 and of the grid
    bounds: tile == O (obstacle), tile == E (goal), steps == max_steps (step
    limit), episodes done == episodes (run end) and, inside
    :class:`~gateware.blocks.coord_unit.CoordUnit`, a coordinate against 0 and
    against the last row / column.

    Parameters
    ----------
    width : int
        Width of both operands (>= 1).

    Members
    -------
    a : ``In(width)``
    b : ``In(width)``
        The unsigned operands.
    eq : ``Out(1)``
        1 when ``a == b``; combinational, no latency.
    """

    def __init__(self, width):
        if not isinstance(width, int) or width < 1:
            raise ValueError(f"EqualityComparator width: expected a positive integer, got {width!r}")
        self.width = width
        super().__init__({"a": In(width), "b": In(width), "eq": Out(1)})

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.eq.eq(self.a == self.b)
        return m
