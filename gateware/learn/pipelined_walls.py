"""Walls in the pipelined learner (docs/spec.md 9.9 and 11.1): the *wall cycle* of a blocked move.

A step's landing cell is the RAMs' address of the next cycle, so the tile that says the move was
blocked (``W``) arrives one cycle after the step. That cycle is the wall cycle: no step is taken, the
update pipeline holds P1 (lagged: nothing moves, so D still counts steps), the episode end is not
decided, and the RAMs are re-addressed at the cell the step was taken from (P1's state), which
becomes the landing cell. From the next cycle the step is a bump: the row and the tile in hand are
those of s' = s, P1 takes m as for a bump (exact: the row's maximum read before its own update;
lagged: the row read) and the reward R_W (``r_wall``).
"""

from amaranth.hdl import Signal


def wall_cycle(m, e):
    """The wall cycle's signal (``running`` and the landing tile is ``W``), from the learner's
    namespace ``e`` (``running``, ``tile``); also adds ``e.p1_wall``, P1's step was blocked by a
    wall (driven by :func:`drive_wall_registers`)."""
    wall = Signal(name="wall")
    m.d.comb += wall.eq(e.running & e.tile[2])
    e.p1_wall = Signal(name="p1_wall")
    return wall


def drive_wall_registers(m, e):
    """``e.p1_wall`` (cleared when a step enters P1, set in its wall cycle) and the landing cell
    ``e.land``, which the wall cycle moves back to P1's state (``e.take``, ``e.wall``, ``e.p``)."""
    with m.If(e.take):
        m.d.sync += e.p1_wall.eq(0)
    with m.Elif(e.wall):
        m.d.sync += [e.p1_wall.eq(1), e.land.eq(e.p[0].s)]
