"""The coordinate unit: thesis ADD/SUB/BUF blocks (section 3.5.1 (viii), (x), Fig 3.14)."""

from amaranth.hdl import Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel.actions import action_set
from qaccel.memmap import MemMap

from gateware.blocks.comparator import EqualityComparator


class CoordUnit(wiring.Component):
    """Target cell of a move and whether it is a bump; purely combinational.

    For each coordinate the action selects ADD (+1), SUB (-1) or BUF (0),
    from the deltas of :mod:`qaccel.actions`. The move is a *bump* when a
    coordinate would leave the grid: SUB at 0 or ADD at the last row /
    column (four :class:`~gateware.blocks.comparator.EqualityComparator`\\ s). A
    diagonal move is a bump as a whole if either coordinate leaves the grid
    (docs/spec.md section 4: no sliding along the wall).

    Parameters
    ----------
    rows, cols : int
        Grid size, 1..256 each; the coordinate widths are
        ``MemMap(rows, cols).row_bits`` / ``col_bits``.
    n_actions : int
        4 or 8 (:func:`qaccel.actions.action_set`).

    Members
    -------
    a : ``In(row_bits)``
    b : ``In(col_bits)``
        Current position (row, column); must be inside the grid.
    action : ``In(A)``
        Executed action code.
    ta : ``Out(row_bits)``
    tb : ``Out(col_bits)``
        Target position ``(a, b) + delta(action)``; meaningful only when ``bump`` is 0.
    bump : ``Out(1)``
        1 when the target is outside the grid (the agent stays where it is).
    """

    def __init__(self, rows, cols, n_actions):
        self.memmap = MemMap(rows, cols)
        if not (1 <= rows <= 256 and 1 <= cols <= 256):
            raise ValueError(f"CoordUnit: grid {rows}x{cols}; expected 1..256 rows and columns")
        self.rows, self.cols = rows, cols
        self.actions = action_set(n_actions)
        rb, cb = self.memmap.row_bits, self.memmap.col_bits
        super().__init__({
            "a": In(rb), "b": In(cb), "action": In(self.actions.bits),
            "ta": Out(rb), "tb": Out(cb), "bump": Out(1),
        })

    def elaborate(self, platform):
        m = Module()
        rb, cb = self.memmap.row_bits, self.memmap.col_bits
        m.submodules.a_first = a_first = EqualityComparator(rb)
        m.submodules.a_last = a_last = EqualityComparator(rb)
        m.submodules.b_first = b_first = EqualityComparator(cb)
        m.submodules.b_last = b_last = EqualityComparator(cb)
        m.d.comb += [
            a_first.a.eq(self.a), a_first.b.eq(0),
            a_last.a.eq(self.a), a_last.b.eq(self.rows - 1),
            b_first.a.eq(self.b), b_first.b.eq(0),
            b_last.a.eq(self.b), b_last.b.eq(self.cols - 1),
        ]
        # Decode the action into ADD/SUB selects per coordinate (BUF when neither).
        a_add, a_sub, b_add, b_sub = Signal(), Signal(), Signal(), Signal()
        with m.Switch(self.action):
            for code, (da, db) in enumerate(self.actions.deltas):
                with m.Case(code):
                    m.d.comb += [a_add.eq(da > 0), a_sub.eq(da < 0), b_add.eq(db > 0), b_sub.eq(db < 0)]
        with m.If(a_add):
            m.d.comb += self.ta.eq(self.a + 1)
        with m.Elif(a_sub):
            m.d.comb += self.ta.eq(self.a - 1)
        with m.Else():
            m.d.comb += self.ta.eq(self.a)
        with m.If(b_add):
            m.d.comb += self.tb.eq(self.b + 1)
        with m.Elif(b_sub):
            m.d.comb += self.tb.eq(self.b - 1)
        with m.Else():
            m.d.comb += self.tb.eq(self.b)
        m.d.comb += self.bump.eq((a_add & a_last.eq) | (a_sub & a_first.eq)
                                 | (b_add & b_last.eq) | (b_sub & b_first.eq))
        return m
