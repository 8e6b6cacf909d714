"""The learner's logic of docs/spec.md section 11: blocked moves on a map with walls (11.1), the tile
under the agent, and the draws of exploring starts (11.2). A mixin of
:class:`gateware.learn.learner.QLearner`, built into the same module; each method adds nothing when
its parameter (``walls``, ``wall_reward``, ``random_starts``) is off, so the default design is unchanged."""

from amaranth.hdl import Cat, Mux, Signal

from qaccel.prng import START_DRAWS
from qaccel.tiles import TILE_BITS, Tile

from gateware.blocks.start_draw import is_free


class WallsAndStarts:
    """The section 11 methods of :class:`QLearner` (``e`` the namespace of its signals)."""

    def _map_registers(self, cfg):
        """The section 11 registers the parameters ask for, added to ``cfg`` (latched at ``start``) and
        to ``registers``: ``cfg_r_wall``; ``cfg_random_starts``, ``drawing`` (this cycle is a draw),
        ``draw_count`` (draws of this episode so far); ``cur_tile`` (the tile under the agent) and
        ``start_tile`` (the start cell's, read at ``start``)."""
        regs = {}
        if self.wall_reward:
            cfg["r_wall"] = Signal.like(self.r_wall, name="cfg_r_wall")
        if self.exploring_starts:
            cfg["random_starts"] = Signal(name="cfg_random_starts")
            regs["drawing"] = Signal(name="drawing")
            regs["draw_count"] = Signal(range(START_DRAWS), name="draw_count")
        if self.walls:
            regs["cur_tile"] = Signal(TILE_BITS, name="cur_tile")
            regs["start_tile"] = Signal(TILE_BITS, name="start_tile")
        for name in ("r_wall", "random_starts"):
            if name in cfg:
                regs[f"cfg_{name}"] = cfg[name]
        self.registers.update(regs)

    def _blocked(self, m, e):
        """Whether this cycle's move is blocked: the grid's edge (``cu.bump``) or, with walls, a target
        holding ``W`` (read from the environment at the target, :meth:`_env_read`)."""
        if not self.walls:
            return e.cu.bump
        blocked = Signal()
        m.d.comb += blocked.eq(e.cu.bump | (e.env.rd.data == int(Tile.W)))
        return blocked

    def _env_read(self, m, e, s2, blocked):
        """The environment read address -- the state landed on; with walls the move's target (and the
        start inputs' cell while idle, latched at ``start``); a draw's cell in a draw -- and the tile
        under the agent after the move (with walls: the tile kept in ``cur_tile`` when ``blocked``)."""
        env = e.env
        e.draw = None
        if not (self.walls or self.exploring_starts):
            m.d.comb += env.rd.addr.eq(s2)
            return env.rd.data
        addr = Mux(e.running, Cat(e.cu.tb, e.cu.ta), Cat(self.start_b, self.start_a)) if self.walls else s2
        if self.exploring_starts:
            e.draw = Signal()            # this cycle is a draw
            m.d.comb += [e.draw.eq(e.running & e.drawing), e.sd.r.eq(e.prng.next)]
            addr = Mux(e.draw, Cat(e.sd.b, e.sd.a), addr)
        m.d.comb += env.rd.addr.eq(addr)
        if not self.walls:
            return env.rd.data
        tile = Signal(TILE_BITS)         # never W: a blocked move keeps the tile under the agent
        m.d.comb += tile.eq(Mux(blocked, e.cur_tile, env.rd.data[:TILE_BITS]))
        return tile

    def _map_start(self, m, e):
        """At an accepted ``start``: the first episode's draws begin (``random_starts`` = 1); with walls
        the start cell's tile (read while idle) is latched."""
        if self.exploring_starts:
            m.d.sync += [e.drawing.eq(self.random_starts), e.draw_count.eq(0)]
        if self.walls:
            tile = e.env.rd.data[:TILE_BITS]
            m.d.sync += [e.start_tile.eq(tile), e.cur_tile.eq(tile)]

    def _map_episode_end(self, m, e):
        """A step that ends an episode: the next episode's draws begin (unless it was the last one);
        with walls the tile under the agent is the start cell's again."""
        if self.exploring_starts:
            m.d.sync += [e.drawing.eq(e.cfg["random_starts"] & ~e.cmp_last.eq), e.draw_count.eq(0)]
        if self.walls:
            m.d.sync += e.cur_tile.eq(e.start_tile)

    def _draw(self, m, e):
        """A draw cycle (docs/spec.md section 11.2): a free drawn cell is the episode's start; after
        the 16th draw without one, the fallback cell (``start_a``, ``start_b``). The update left in L
        by the last episode's last step is applied in the first draw (the late lane, with the row of
        ``l_mrow``), so L is empty afterwards."""
        sd, data, cfg = e.sd, e.env.rd.data, e.cfg
        m.d.sync += e.l_valid.eq(0)
        with m.If(is_free(data)):
            m.d.sync += [e.a.eq(sd.a), e.b.eq(sd.b), e.drawing.eq(0)]
            if self.walls:
                m.d.sync += e.cur_tile.eq(data[:TILE_BITS])
        with m.Elif(e.draw_count == START_DRAWS - 1):
            m.d.sync += [e.a.eq(cfg["start_a"]), e.b.eq(cfg["start_b"]), e.drawing.eq(0)]
            if self.walls:
                m.d.sync += e.cur_tile.eq(e.start_tile)
        with m.Else():
            m.d.sync += e.draw_count.eq(e.draw_count + 1)
