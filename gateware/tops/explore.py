"""Walls and exploring starts on the thesis top (docs/spec.md sections 11.1, 11.2).

:class:`~gateware.tops.thesis.QAccelerator` calls these only when built with ``walls=True`` or
``random_starts=True``; without them its design is the one of sections 4-10, unchanged.

*Walls.* The environment memory is 3 bits wide and read at the **target** of the move (in the
cycle of the step, as before). The move is blocked when the target is off the grid (the
CoordUnit's bump) or its word is ``W`` (bit 2, the only code that has it): the position stays, and
the tile under the agent is that of the current cell, kept in the register ``tile_here`` (bit 0 of
the cell's code: ``S`` 0, ``T`` 1; an agent only stands on ``S`` or ``T``). ``tile_here`` takes the
landing tile at every step that moves, and the start cell's tile at an episode's start; the start
cell's tile (of ``start_a``/``start_b``) is read at the accepted ``start``, while the top is idle and
its environment read port free, and kept in ``tile_start`` (a write to that cell in the same cycle
is forwarded, so the run sees the written tile, as the first step sees every write of that cycle).
The record's ``last_tile`` stays 2 bits wide: a blocked step's tile is ``S`` or ``T``, a move's
``S``, ``T``, ``O`` or ``E``, never ``W``. A step is still one cycle: its path gains the ``W`` test
and the blocked muxes after the environment read, and the read address a 2:1 mux (the idle read;
3:1 with exploring starts). Measured on OSU018 (``qaccel.synth``, 4 actions): walls add 15 % of the
area on 8 x 8 and 20 % on 16 x 16 (mostly the third bit of every environment word) and cost 0 % and
4 % of fmax; exploring starts add 2 % and 0.6 % of the area.

*Exploring starts.* With the input ``random_starts`` latched at 1, every episode begins with
draws, one a cycle, before its first step: the PRNG register (one draw ahead, so it holds the
draw's r) names a cell through :class:`~gateware.blocks.start_draw.StartDraw`, the environment
memory is read there and the cell taken when its tile is ``S`` or ``T``; otherwise the PRNG
advances and the next cycle draws again. The 16th draw that finds no free cell takes the
fallback cell the host puts on ``start_a``/``start_b`` (latched at ``start``). The PRNG advances
once per draw and once per step, as :func:`qaccel.maps.starts.exploring_start` and
:func:`sw.model.run` do. An episode costs its steps plus its draws (1 to 16) in cycles.
"""

from amaranth.hdl import Cat, Mux, Signal

from qaccel.prng import START_DRAWS

from gateware.blocks.start_draw import is_free

#: Width of the draw counter (draws 0 .. START_DRAWS - 1 of an episode).
DRAW_BITS = (START_DRAWS - 1).bit_length()

#: The registers a top with walls adds to :data:`~gateware.tops.thesis.REGISTERS`.
WALL_REGISTERS = ("tile_here", "tile_start")
#: The registers a top with exploring starts adds.
START_REGISTERS = ("cfg_random_starts", "drawing", "draws")


def extra_registers(walls, random_starts):
    """``{name: width}`` of the registers walls and exploring starts add (reset 0)."""
    widths = {}
    if walls:
        widths.update(tile_here=1, tile_start=1)
    if random_starts:
        widths.update(cfg_random_starts=1, drawing=1, draws=DRAW_BITS)
    return widths


def drive_move_and_read(m, top, blk, s):
    """The next position ``s.na``/``s.nb``, the environment read address and the tile under the agent
    ``s.tile`` (2 bits) of a top with walls or exploring starts; sets ``s.blocked`` (walls) and
    ``s.free`` (exploring starts: the word read is ``S`` or ``T``)."""
    env, cu = blk.env_sram, blk.coord_unit
    rd = env.rd.data
    if top.walls:
        s.blocked = Signal(name="blocked")
        s.tile = Signal(2, name="tile")
        m.d.comb += [
            s.blocked.eq(cu.bump | rd[2]),                  # off the grid, or W (0b100) at the target
            s.na.eq(Mux(s.blocked, s.a, cu.ta)),
            s.nb.eq(Mux(s.blocked, s.b, cu.tb)),
            s.tile.eq(Mux(s.blocked, Cat(s.tile_here, 0), rd[:2])),
        ]
        addr = Mux(s.running, Cat(cu.tb, cu.ta), Cat(top.start_b, top.start_a))   # idle: the start cell
    else:
        m.d.comb += [s.na.eq(Mux(cu.bump, s.a, cu.ta)), s.nb.eq(Mux(cu.bump, s.b, cu.tb))]
        addr = Cat(s.nb, s.na)
        s.tile = rd
    if top.has_random_starts:
        sd = blk.start_draw
        m.d.comb += sd.r.eq(blk.prng.next)
        addr = Mux(s.drawing, Cat(sd.b, sd.a), addr)
        s.free = Signal(name="free")
        m.d.comb += s.free.eq(is_free(rd))
    m.d.comb += env.rd.addr.eq(addr)


def start_tile(m, top, blk):
    """Bit 0 of the tile at (``start_a``, ``start_b``) as read while idle (walls), with a write to that
    cell in this cycle forwarded."""
    wr = top.env_wr
    bit = Signal(name="start_tile")
    m.d.comb += bit.eq(Mux(wr.en & (wr.addr == Cat(top.start_b, top.start_a)), wr.data[0], blk.env_sram.rd.data[0]))
    return bit


def drive_accept(m, top, blk, s):
    """At the accepted ``start`` (inside ``with m.If(accept)``): the start cell's tile (walls), the
    latched ``random_starts`` and the first episode's draws (exploring starts)."""
    if top.walls:
        bit = start_tile(m, top, blk)
        m.d.sync += [s.tile_here.eq(bit), s.tile_start.eq(bit)]
    if top.has_random_starts:
        m.d.sync += [s.cfg_random_starts.eq(top.random_starts), s.drawing.eq(top.random_starts), s.draws.eq(0)]


def drive_step_end(m, top, s, last):
    """At a step that ends an episode (inside ``with m.If(ends)``): back to the start cell's tile
    (walls); the next episode's draws unless ``last`` (exploring starts)."""
    if top.walls:
        m.d.sync += s.tile_here.eq(s.tile_start)
    if top.has_random_starts:
        m.d.sync += s.drawing.eq(s.cfg_random_starts & ~last)


def drive_step_move(m, top, s):
    """At a step that ends no episode (inside its ``with m.Else()``): the tile under the agent (walls)."""
    if top.walls:
        m.d.sync += s.tile_here.eq(s.tile[0])


def drive_draw(m, top, blk, s):
    """A draw cycle (inside ``with m.Elif(draw)``): the drawn cell when free, else the next draw, or
    after the 16th the fallback cell (the latched ``start_a``/``start_b``)."""
    sd, rd = blk.start_draw, blk.env_sram.rd.data
    last = s.draws == START_DRAWS - 1
    with m.If(s.free):
        m.d.sync += [s.a.eq(sd.a), s.b.eq(sd.b), s.drawing.eq(0), s.draws.eq(0)]
        if top.walls:
            m.d.sync += s.tile_here.eq(rd[0])
    with m.Elif(last):
        m.d.sync += [s.a.eq(s.cfg_start_a), s.b.eq(s.cfg_start_b), s.drawing.eq(0), s.draws.eq(0)]
        if top.walls:
            m.d.sync += s.tile_here.eq(s.tile_start)
    with m.Else():
        m.d.sync += s.draws.eq(s.draws + 1)


def env_use(top, blk, s, step):
    """The cycles whose environment word is used (docs/spec.md section 10.2): every step (with walls,
    every step whose target is inside the grid: its word decides the move) and every draw."""
    use = step & ~blk.coord_unit.bump if top.walls else step
    return use | s.draw if top.has_random_starts else use

