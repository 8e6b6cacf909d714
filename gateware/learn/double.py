"""Double Q-learning on the chip (docs/spec.md 9.10): :class:`DoubleQLearner`, exact against
:func:`sw.double.learn_double`."""

from amaranth.hdl import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from qaccel.learnconfig import DOUBLE_TABLE_BIT, FRACTION_BITS
from qaccel.memmap import MemMap
from qaccel.record import layout as record_layout
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS, Tile

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.env_sram import EnvSRAM
from gateware.blocks.prng import PRNG
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.slip import Slip
from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.learn.q_update import QUpdate
from gateware.learn.row_argmax import RowArgmax

#: The actions of the double learner: 4 (bit 18 of the draw must be free, docs/spec.md 9.10).
N_ACTIONS = 4
#: Cycles a step takes (READ, MOVE, UPDATE) and the fixed cycles of a run (the start cycle, INIT and
#: the last record's cycle in DONE): docs/spec.md 9.10.
STEP_CYCLES = 3
RUN_OVERHEAD = 3


def run_cycles(steps):
    """The cycles of a run of ``steps`` steps with an always-ready consumer: RUN_OVERHEAD + 3 * steps."""
    return RUN_OVERHEAD + STEP_CYCLES * steps


class DoubleQLearner(wiring.Component):
    """Double Q-learning in a multi-cycle FSM, exact against :func:`sw.double.learn_double`.

    ``start`` latches every run-time input (cycle 0); INIT (cycle 1) loads the PRNG and the epsilon
    schedule, puts the agent on (``start_a``, ``start_b``) and latches the start tile. Each step then
    takes three cycles:

    - READ: the state's address goes to both tables' synchronous read ports;
    - MOVE: both rows of s are out: the choice (epsilon test on the draw r, else the argmax of
      QA[s] + QB[s] in W + 1 bits, lowest code on a tie), the slip, the move (a bump or, with
      ``walls``, a wall stays put), the tile (the environment read at the target, asynchronously),
      the reward; the table bit r[18], the chosen entry of that table and the reward are latched,
      the position moves and s' goes to the read ports;
    - UPDATE: both rows of s' are out: m = 0 on a terminal tile, else the other table's entry at the
      updated table's argmax (lowest code); QUpdate writes the one entry; the PRNG advances; at an
      episode's end the record register loads (waiting here while it is still full and not taken)
      and e decays.

    A run takes :func:`run_cycles` (steps) cycles with an always-ready consumer. There is no policy
    memory: the host reads both tables back (``qa_addr``/``qa_data``, ``qb_addr``/``qb_data``,
    combinational, while idle) and forms the policy words (9.10).

    Parameters
    ----------
    rows, cols : int
        The grid (1..32 each); memory addresses are :class:`qaccel.memmap.MemMap`'s.
    q_bits, episode_bits, step_bits : int
        W and the counter widths.
    env_init : list of int
        The environment words in address order (:func:`qaccel.pack.env_words`).
    q_init : list of list of int, optional
        The starting rows of both tables in address order (default zero).
    walls : bool
        A map with walls: 3-bit tiles, a move into ``W`` is blocked (docs/spec.md 11.1).

    Members
    -------
    start : ``In(1)``; busy, done, saturated : ``Out(1)``
    seed : ``In(32)``; episodes : ``In(episode_bits)``; max_steps : ``In(step_bits)``
    alpha, gamma, eps0, eps_min, decay : ``In(16)``; slippery : ``In(1)``
    r_step, r_obstacle, r_goal, r_wall : ``In(signed(W))``; start_a, start_b : ``In``
    results : ``Out(stream.Signature(qaccel.record.layout(...)))``
    qa_addr, qb_addr : ``In(addr_bits)``; qa_data, qb_data : ``Out``, a row of 4 values
    """

    def __init__(self, rows, cols, q_bits, episode_bits, step_bits, env_init, q_init=None, walls=False):
        self.rows, self.cols = rows, cols
        self.mm = MemMap(rows, cols)
        self.q_bits, self.episode_bits, self.step_bits = q_bits, episode_bits, step_bits
        self.n_actions = N_ACTIONS
        self.walls = bool(walls)
        self.env_init = list(env_init)
        self.q_init = None if q_init is None else [[int(v) for v in row] for row in q_init]
        self.row_layout = data.ArrayLayout(signed(q_bits), N_ACTIONS)
        self.layout = record_layout(episode_bits, step_bits)
        w, rb, cb, ab = q_bits, self.mm.row_bits, self.mm.col_bits, self.mm.addr_bits
        members = {
            "start": In(1), "busy": Out(1), "done": Out(1), "saturated": Out(1),
            "seed": In(32), "episodes": In(episode_bits), "max_steps": In(step_bits), "slippery": In(1),
            "start_a": In(rb), "start_b": In(cb),
            "results": Out(stream.Signature(self.layout)),
            "qa_addr": In(ab), "qa_data": Out(self.row_layout), "qb_addr": In(ab), "qb_data": Out(self.row_layout),
        }
        for name in ("alpha", "gamma", "eps0", "eps_min", "decay"):
            members[name] = In(FRACTION_BITS)
        for name in ("r_step", "r_obstacle", "r_goal", "r_wall"):
            members[name] = In(signed(w))
        super().__init__(members)

    def inputs(self):
        """Names of the run-time inputs latched at ``start``, in a fixed order."""
        return ("seed", "episodes", "max_steps", "slippery", "start_a", "start_b", "alpha", "gamma", "eps0",
                "eps_min", "decay", "r_step", "r_obstacle", "r_goal", "r_wall")

    def _addr(self, a, b):
        """The memory address (a << col_bits) | b of a cell."""
        return Cat(b, a)

    def _tables(self, m):
        """QA and QB: (sync read port, write port) each, and the host's combinational read ports."""
        init = [] if self.q_init is None else self.q_init
        ports = []
        for name, addr, out in (("qa", self.qa_addr, self.qa_data), ("qb", self.qb_addr, self.qb_data)):
            mem = Memory(shape=self.row_layout, depth=self.mm.depth, init=init)
            m.submodules[name] = mem
            host = mem.read_port(domain="comb")
            m.d.comb += [host.addr.eq(addr), out.eq(host.data)]
            ports.append((mem.read_port(transparent_for=()), mem.write_port(granularity=1)))
        return ports

    def _blocks(self, m, reg):
        """The datapath blocks, wired to the latched inputs ``reg``: (prng, eps, sum_arg, next_arg, slip,
        move, update, env)."""
        w = self.q_bits
        m.submodules.prng = prng = PRNG()
        m.submodules.eps = eps = EpsilonSchedule()
        m.submodules.sum_argmax = sum_arg = RowArgmax(N_ACTIONS, w + 1)
        m.submodules.next_argmax = next_arg = RowArgmax(N_ACTIONS, w)
        m.submodules.slip = slip = Slip(N_ACTIONS)
        m.submodules.move = mv = CoordUnit(self.rows, self.cols, N_ACTIONS)
        m.submodules.update = up = QUpdate(w)
        m.submodules.env = env = EnvSRAM(self.rows, self.cols, init=self.env_init,
                                         tile_bits=WALL_TILE_BITS if self.walls else TILE_BITS)
        m.d.comb += [prng.seed.eq(reg["seed"]), eps.e0.eq(reg["eps0"]), eps.e_min.eq(reg["eps_min"]),
                     eps.decay_q.eq(reg["decay"]), up.alpha.eq(reg["alpha"]), up.gamma.eq(reg["gamma"])]
        return prng, eps, sum_arg, next_arg, slip, mv, up, env

    def elaborate(self, platform):
        m = Module()
        w, rb, cb = self.q_bits, self.mm.row_bits, self.mm.col_bits
        reg = {name: Signal.like(getattr(self, name), name=f"cfg_{name}") for name in self.inputs()}
        with m.If(self.start):
            m.d.sync += [reg[name].eq(getattr(self, name)) for name in self.inputs()]

        prng, eps, sum_arg, next_arg, slip, mv, up, env = self._blocks(m, reg)
        (rd_a, wr_a), (rd_b, wr_b) = self._tables(m)

        a, b = Signal(rb, name="a"), Signal(cb, name="b")
        here, start_tile = Signal(env.tile_bits, name="here_tile"), Signal(env.tile_bits, name="start_tile")
        episode, steps = Signal(self.episode_bits, name="episode"), Signal(self.step_bits, name="steps")
        s_addr = Signal(self.mm.addr_bits, name="s_addr")
        c_r, which_r = Signal(2, name="c_r"), Signal(name="which_r")
        q_old, rho_r = Signal(signed(w), name="q_old"), Signal(signed(w), name="rho_r")
        tile_r, terminal_r, saturated = Signal(env.tile_bits, name="tile_r"), Signal(name="terminal_r"), Signal()
        m.d.comb += self.saturated.eq(saturated)

        # MOVE: choose on QA[s] + QB[s], slip, move, the tile and the reward
        r = prng.next
        sums = Signal(data.ArrayLayout(signed(w + 1), N_ACTIONS), name="sums")
        m.d.comb += [sums[i].eq(rd_a.data[i] + rd_b.data[i]) for i in range(N_ACTIONS)]
        c = Signal(2, name="chosen")
        m.d.comb += [sum_arg.row.eq(sums), c.eq(Mux(r[:16] < eps.e, r[16:18], sum_arg.argmax)),
                     slip.r.eq(r), slip.enable.eq(reg["slippery"]), slip.action_in.eq(c),
                     mv.a.eq(a), mv.b.eq(b), mv.action.eq(slip.action)]
        blocked = Signal(name="blocked")
        m.d.comb += blocked.eq(mv.bump | (env.rd.data == Tile.W) if self.walls else mv.bump)
        tile = Signal(env.tile_bits, name="tile")
        na, nb = Signal(rb, name="na"), Signal(cb, name="nb")
        m.d.comb += [tile.eq(Mux(blocked, here, env.rd.data)), na.eq(Mux(blocked, a, mv.ta)),
                     nb.eq(Mux(blocked, b, mv.tb))]
        rho = Mux(blocked, reg["r_wall"], Mux(tile == Tile.E, reg["r_goal"],
                                              Mux(tile == Tile.O, reg["r_obstacle"], reg["r_step"])))
        which = r[DOUBLE_TABLE_BIT]

        # UPDATE: the updated table's argmax at s', valued by the other table
        upd_row = Mux(which_r, rd_b.data.as_value(), rd_a.data.as_value())
        other_row = Signal(self.row_layout, name="other_row")
        m.d.comb += [next_arg.row.eq(upd_row), other_row.eq(Mux(which_r, rd_a.data.as_value(), rd_b.data.as_value())),
                     up.q_old.eq(q_old), up.rho.eq(rho_r), up.m.eq(Mux(terminal_r, 0, other_row[next_arg.argmax]))]
        for wr in (wr_a, wr_b):
            m.d.comb += [wr.addr.eq(s_addr), wr.data.eq(Cat(*[up.new] * N_ACTIONS))]
        steps_next = Signal(self.step_bits, name="steps_next")
        episode_end, stall, load = Signal(name="episode_end"), Signal(name="stall"), Signal(name="load_record")
        res = self.results
        m.d.comb += [steps_next.eq(steps + 1), episode_end.eq(terminal_r | (steps_next == reg["max_steps"])),
                     stall.eq(episode_end & res.valid & ~res.ready)]
        drive_record_register(m, res, load, episode, tile_r[:2], steps_next, tile_r == Tile.E)

        here_addr = self._addr(a, b)
        with m.FSM(name="double"):
            with m.State("IDLE"):
                with m.If(self.start):
                    m.next = "INIT"
            with m.State("INIT"):
                m.d.comb += [self.busy.eq(1), prng.load.eq(1), eps.load.eq(1),
                             env.rd.addr.eq(self._addr(reg["start_a"], reg["start_b"]))]
                m.d.sync += [a.eq(reg["start_a"]), b.eq(reg["start_b"]), episode.eq(0), steps.eq(0),
                             saturated.eq(0), here.eq(env.rd.data), start_tile.eq(env.rd.data)]
                m.next = "READ"
            with m.State("READ"):
                m.d.comb += [self.busy.eq(1), rd_a.addr.eq(here_addr), rd_b.addr.eq(here_addr)]
                m.d.sync += s_addr.eq(here_addr)
                m.next = "MOVE"
            with m.State("MOVE"):
                m.d.comb += [self.busy.eq(1), env.rd.addr.eq(self._addr(mv.ta, mv.tb)),
                             rd_a.addr.eq(self._addr(na, nb)), rd_b.addr.eq(self._addr(na, nb))]
                m.d.sync += [c_r.eq(c), which_r.eq(which), q_old.eq(Mux(which, rd_b.data[c], rd_a.data[c])),
                             rho_r.eq(rho), tile_r.eq(tile), terminal_r.eq((tile == Tile.O) | (tile == Tile.E)),
                             a.eq(na), b.eq(nb), here.eq(tile)]
                m.next = "UPDATE"
            with m.State("UPDATE"):
                m.d.comb += self.busy.eq(1)
                with m.If(~stall):
                    m.d.comb += prng.advance.eq(1)
                    with m.If(which_r):
                        m.d.comb += wr_b.en.eq(1 << c_r)
                    with m.Else():
                        m.d.comb += wr_a.en.eq(1 << c_r)
                    m.d.sync += [saturated.eq(saturated | up.clamped), steps.eq(steps_next)]
                    with m.If(episode_end):
                        m.d.comb += [load.eq(1), eps.decay.eq(1)]
                        m.d.sync += [episode.eq(episode + 1), steps.eq(0), a.eq(reg["start_a"]),
                                     b.eq(reg["start_b"]), here.eq(start_tile)]
                        with m.If(episode + 1 == reg["episodes"]):
                            m.next = "DONE"
                        with m.Else():
                            m.next = "READ"
                    with m.Else():
                        m.next = "READ"
            with m.State("DONE"):
                m.d.comb += [self.done.eq(~res.valid), self.busy.eq(res.valid)]
                with m.If(self.start):
                    m.next = "INIT"
        return m
