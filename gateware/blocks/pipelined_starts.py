"""Exploring starts in the pipelined learner (docs/spec.md 9.9 and 11.2): the draws before each episode's
first step, for :class:`gateware.learn.pipelined.PipelinedLearner` with ``random_starts`` (its namespace
``e``). Here rather than beside ``pipelined_walls`` because ``gateware/learn`` holds its 20 modules.

With the input ``random_starts`` = 1 every episode begins with draws, one a cycle. Draw j is *addressed*
in one cycle: the PRNG advances (as for a step), :class:`~gateware.blocks.start_draw.StartDraw` names the
cell from the draw and both RAMs are addressed at it (it becomes the landing cell ``e.land``). In the next
cycle, its *probe*, the tile and the Q row arrive: a free tile (``S``, ``T``) makes it the episode's start,
and the first step may be taken there as any step from the landing cell (the interlock applies); a tile
that is not free has the next draw addressed in that same cycle; the probe of the 16th draw that is not
free takes the first step from the fallback cell (``start_a``, ``start_b``) with the start row register
(the fallback's row, read in cycle 1 and written through), as a fixed start's first step is taken. That
step never waits: 16 cycles after the first draw the update pipeline is empty (exact; P2 .. PS move on
every cycle) or holds no write (lagged: nothing moves while drawing), so there is no hazard and no port
cycle. A start drawn free may wait (exact: its row in flight; single port: a port cycle); the RAMs stay
addressed at it, the landing cell, until it is taken.

The first draw of an episode is addressed in the cycle its previous episode's end is decided (cycle 1 for
the run's first), or as soon as P1, the last step's update, no longer needs the RAMs' row: exact, when P1
moves on (it waits while an older update of its landing row is in flight); lagged, at once, P1's m and
reward taken then (nothing is written while drawing, so they are those of the cycle P1 moves on), in the
single-port form after a port cycle. A cycle with a draw addressed is not a stall; a cycle in which the
first draw waits, or a start found whose first step waits, is.
"""

from amaranth.hdl import Cat, Mux, Signal, signed

from qaccel.prng import START_DRAWS

from gateware.blocks.start_draw import StartDraw, is_free


def add_start_draws(m, e, rows, cols, q_bits):
    """Add the draws' registers and signals to ``e`` (a ``rows`` x ``cols`` learner with W = ``q_bits``):
    ``e.cfg["random_starts"]`` (latched at ``start``), ``drawing`` (the episode's start is being drawn),
    ``probe`` (the RAMs deliver the cell drawn last cycle), ``draw_count`` (that draw's number, from 0),
    ``draw`` (a draw is addressed now), ``draw_block`` (no step may be taken: the start is not yet known),
    ``fallback`` (the 16th probe failed) and P1's held m and reward (lagged)."""
    e.cfg["random_starts"] = Signal(name="cfg_random_starts")
    m.submodules.start_draw = e.sd = StartDraw(rows, cols)
    e.drawing, e.probe, e.draw = Signal(name="drawing"), Signal(name="probe"), Signal(name="draw")
    e.draw_count = Signal(range(START_DRAWS), name="draw_count")
    e.draw_block, e.fallback = Signal(name="draw_block"), Signal(name="fallback")
    e.held = Signal(name="p1_held")  # lagged: P1's m and reward were taken at the first draw
    e.held_m, e.held_rho = Signal(signed(q_bits), name="p1_held_m"), Signal(signed(q_bits), name="p1_held_rho")


def drive_start_draws(m, e, random_starts):
    """Drive the draws (the module docstring) from ``e`` after the learner's own logic (these statements
    come last, so they override the RAMs' address, ``new_ep``, ``stall``, the PRNG's advance and, in a
    probe, the wall cycle); ``random_starts`` is the input latched at ``start``."""
    rs, p1, cfg = e.cfg["random_starts"], e.p[0], e.cfg
    free, resolved, row_ok = Signal(name="draw_free"), Signal(name="draw_resolved"), e.row_ok
    last_draw = e.draw_count == START_DRAWS - 1
    # lagged: P1's m is the row in hand, unless it is a port cycle's (single port); exact: P1 moves on
    lagged_ok = 1 if row_ok is None else e.held | e.terminal | row_ok
    p1_ok = ~p1.valid | Mux(cfg["lagged"], lagged_ok, e.move1)
    row_loaded = 1 if row_ok is None else ~e.run_first | row_ok   # the fallback's row is read at the start
    m.d.comb += [
        free.eq(is_free(e.tile)),
        resolved.eq(e.probe & (free | last_draw)),
        e.fallback.eq(e.probe & ~free & last_draw),
        e.draw_block.eq(rs & (e.do_end | e.drawing & ~resolved)),
        e.draw.eq(e.running & rs & (e.do_end & ~e.last_ep | e.drawing & ~resolved) & p1_ok & row_loaded),
        e.sd.r.eq(e.prng.next),
        e.prng.advance.eq(e.take | e.draw),
    ]
    with m.If(rs):
        m.d.comb += e.new_ep.eq(e.fallback)  # a drawn start's first step is one from the landing cell
    drawn = Cat(e.sd.b, e.sd.a)
    with m.If(e.draw):
        m.d.comb += [e.qram.rd.addr.eq(drawn), e.env.rd.addr.eq(drawn), e.stall.eq(0)]
    if e.wall is not None:
        with m.If(e.probe):                 # a drawn W is a failed draw, not a blocked move
            m.d.comb += e.wall.eq(0)
    _draw_registers(m, e, random_starts, drawn, resolved, row_loaded)


def _draw_registers(m, e, random_starts, drawn, resolved, row_loaded):
    """The draws' registers, the landing cell of a draw, the start row read at the run's start, and P1's
    m and reward held in lagged mode (put into P2 when P1 moves on)."""
    rs, p1, p2 = e.cfg["random_starts"], e.p[0], e.p[1]
    m.d.sync += e.probe.eq(e.draw)
    with m.If(e.accept):
        m.d.sync += [e.drawing.eq(random_starts), e.held.eq(0)]
    with m.If(e.do_end & rs):
        m.d.sync += [e.drawing.eq(~e.last_ep), e.steps.eq(0)]
    with m.If(resolved):
        m.d.sync += e.drawing.eq(0)
    with m.If(e.draw):
        m.d.sync += [e.land.eq(drawn), e.draw_count.eq(Mux(e.probe, e.draw_count + 1, 0))]
    with m.If(e.running & e.run_first & rs & row_loaded):
        m.d.sync += [e.start_row.eq(e.ram_row), e.run_first.eq(0)]
    with m.If(e.take):
        m.d.sync += e.held.eq(0)
    with m.Elif(e.draw & p1.valid & e.cfg["lagged"] & ~e.held):
        m.d.sync += [e.held.eq(1), e.held_m.eq(e.m1), e.held_rho.eq(e.rho)]
    with m.If(e.move_rest & e.held):
        m.d.sync += [p2.data["m"].eq(e.held_m), p2.data["rho"].eq(e.held_rho)]
