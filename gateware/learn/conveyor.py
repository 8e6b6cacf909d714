"""The conveyor case in gateware: the arm and the part learning together (docs/spec.md sections 13, 13.7).

:class:`ConveyorLearner` runs :func:`sw.conveyor.learn_conveyor` bit for bit: two tabular Q-learners
with relative states on one grid, stepping in the same cycles, each with its own PRNG, table and
update datapath, sharing the positions and the worker's cell.
"""

from types import SimpleNamespace

from amaranth.hdl import Cat, Const, Module, Mux, Signal, signed, unsigned
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from qaccel.learnconfig import FRACTION_BITS
from qaccel.memmap import MemMap
from qaccel.prng import AGENT_SEED_XOR, START_DRAWS

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.prng import PRNG
from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.learn.q_update import QUpdate
from gateware.learn.row_argmax import RowArgmax

#: The record's ``outcome`` codes, in the order of :data:`sw.conveyor.OUTCOMES`.
OUTCOME_CAUGHT, OUTCOME_REACHED, OUTCOME_OUT = 0, 1, 2
#: Cycles a step takes (READ, MOVE, UPDATE) and the fixed cycles of a run (INIT, the last record's
#: cycle in DONE, and the start cycle itself): docs/spec.md 13.7.
STEP_CYCLES = 3
RUN_OVERHEAD = 3


def return_bits(q_bits, step_bits):
    """Width of an episode's return: up to 2^step_bits - 1 rewards of W bits, exactly."""
    return q_bits + step_bits + 1


def record_layout(rows, cols, q_bits, episode_bits, step_bits):
    """The payload of one ``results`` record (one :class:`sw.conveyor.EpisodeRecord`)."""
    mm = MemMap(rows, cols)
    rbits = return_bits(q_bits, step_bits)
    return data.StructLayout({
        "episode": unsigned(episode_bits), "outcome": unsigned(2), "moves": unsigned(step_bits),
        "worker_a": unsigned(mm.row_bits), "worker_b": unsigned(mm.col_bits),
        "arm_return": signed(rbits), "part_return": signed(rbits),
    })


def run_cycles(draws, moves):
    """The cycles of a run (from the one with ``start`` to the first with ``done``, an always-ready
    consumer): RUN_OVERHEAD + sum over episodes of (worker draws + STEP_CYCLES * moves)."""
    return RUN_OVERHEAD + sum(draws) + STEP_CYCLES * sum(moves)


class ConveyorLearner(wiring.Component):
    """Two Q-learners in one accelerator, exact against :func:`sw.conveyor.learn_conveyor`.

    A multi-cycle FSM (docs/spec.md 13.7). ``start`` latches every run-time input (cycle 0); INIT
    (cycle 1) loads both PRNGs (the arm's from ``seed``, the part's from seed ^ 0x9E3779B9, or that
    constant when the XOR is 0) and the epsilon schedule. Each episode then takes one DRAW cycle per
    worker draw (1..16: section 11.2 in the worker box, the arm's PRNG advancing each time) and three
    cycles per step:

    - READ: both state indices from the position registers go to the tables' read ports;
    - MOVE: both rows are out; each agent chooses (its own r, the shared threshold e), both move
      (CoordUnit: a bump stays, which is 13.1's clip for the 4 actions), the reach and catch tests,
      the obstacle resets and the rewards; the positions registers take the new cells and both s'
      indices (from the new cells, combinationally) go to the read ports;
    - UPDATE: both s' rows are out: m = 0 on a catch or reach, else the row's max; both QUpdates
      write their entry (one lane each, granularity one value); the PRNGs advance; at an episode's
      end the record register loads (waiting here while it is still full), e decays.

    Each update lane sees the other agent's move through the shared position registers: both s'
    are computed after both moves and both resets of the same step (13.3 step 7), so the arm's s'
    holds the part's new cell and the part's s' the arm's. A run takes
    :func:`run_cycles` (draws, moves) cycles with an always-ready consumer. The tables start at zero
    (the memories' initial value); a second run without a reset starts from the first's tables.

    Parameters
    ----------
    cfg : sw.conveyor.ConveyorConfig
        Elaboration-time: the grid, obstacles (a constant cell list), view bounds (Va, Vb), W and the
        counter widths (the arm's ``episode_bits``/``step_bits``). Its numbers are run-time inputs.

    Members
    -------
    start : ``In(1)``; busy, done, saturated : ``Out(1)``
    seed : ``In(32)``; episodes : ``In(episode_bits)``; max_moves : ``In(step_bits)``
    alpha_arm, gamma_arm, alpha_part, gamma_part, eps0, eps_min, decay : ``In(16)``
    arm_r_step, arm_r_obstacle, arm_r_goal, part_r_step, part_r_obstacle, part_r_goal, part_r_wall :
    ``In(signed(W))``; worker_rows, worker_cols : ``In(9)``; worker_a, worker_b : ``In``, the fallback cell
    results : ``Out(stream.Signature(record_layout(...)))``
    arm_addr, part_addr : ``In``; arm_data, part_data : ``Out``, a row of 4 values: the host read ports
    of the two tables (combinational; read them back after ``done``)
    """

    def __init__(self, cfg):
        self.cfg = cfg
        self.rows, self.cols = cfg.rows, cfg.cols
        self.mm = MemMap(cfg.rows, cfg.cols)
        self.q_bits = cfg.arm.q_bits
        self.episode_bits, self.step_bits = cfg.arm.episode_bits, cfg.arm.step_bits
        self.va, self.vb = cfg.bounds
        self.n_arm, self.n_part = cfg.arm_states, cfg.part_states
        self.row_layout = data.ArrayLayout(signed(self.q_bits), 4)
        self.layout = record_layout(cfg.rows, cfg.cols, self.q_bits, self.episode_bits, self.step_bits)
        w, rb, cb = self.q_bits, self.mm.row_bits, self.mm.col_bits
        members = {
            "start": In(1), "busy": Out(1), "done": Out(1), "saturated": Out(1),
            "seed": In(32), "episodes": In(self.episode_bits), "max_moves": In(self.step_bits),
            "worker_rows": In(9), "worker_cols": In(9), "worker_a": In(rb), "worker_b": In(cb),
            "results": Out(stream.Signature(self.layout)),
            "arm_addr": In(range(self.n_arm)), "arm_data": Out(self.row_layout),
            "part_addr": In(range(self.n_part)), "part_data": Out(self.row_layout),
        }
        for name in ("alpha_arm", "gamma_arm", "alpha_part", "gamma_part", "eps0", "eps_min", "decay"):
            members[name] = In(FRACTION_BITS)
        for name in self.reward_names():
            members[name] = In(signed(w))
        super().__init__(members)

    @staticmethod
    def reward_names():
        """The reward inputs: the arm's R_T, R_O, R_E (catch); the part's R_T, R_O, R_E (reach), R_W (caught)."""
        return ("arm_r_step", "arm_r_obstacle", "arm_r_goal", "part_r_step", "part_r_obstacle", "part_r_goal",
                "part_r_wall")

    def inputs(self):
        """Names of the run-time inputs latched at ``start``, in a fixed order."""
        return ("seed", "episodes", "max_moves", "worker_rows", "worker_cols", "worker_a", "worker_b",
                "alpha_arm", "gamma_arm", "alpha_part", "gamma_part", "eps0", "eps_min", "decay",
                *self.reward_names())

    # ------------------------------------------------------------------ combinational helpers
    def _is_obstacle(self, a, b):
        """1 when (a, b) is one of the design's obstacle cells (a constant list)."""
        hit = Const(0, 1)
        for oa, ob in self.cfg.obstacles:
            hit = hit | ((a == oa) & (b == ob))
        return hit

    def _offset(self, m, a1, b1, a2, b2, name):
        """o(a1 - a2, b1 - b2) of docs/spec.md 13.2 (components clamped to the view bounds)."""
        va, vb = self.va, self.vb
        rb, cb = self.mm.row_bits, self.mm.col_bits
        dr, dc = Signal(signed(rb + 1), name=f"{name}_dr"), Signal(signed(cb + 1), name=f"{name}_dc")
        cr, cc = Signal(signed(rb + 2), name=f"{name}_cr"), Signal(signed(cb + 2), name=f"{name}_cc")
        idx = Signal(range(self.n_arm), name=f"{name}_o")
        m.d.comb += [
            dr.eq(a1 - a2), dc.eq(b1 - b2),
            cr.eq(Mux(dr < -va, -va, Mux(dr > va, va, dr)) + va),
            cc.eq(Mux(dc < -vb, -vb, Mux(dc > vb, vb, dc)) + vb),
            idx.eq(cr * (2 * vb + 1) + cc),
        ]
        return idx

    def _states(self, m, arm, part, worker, name):
        """(arm state, part state) of positions ``arm``, ``part``, ``worker`` ((a, b) pairs)."""
        sa = self._offset(m, arm[0], arm[1], part[0], part[1], f"{name}_ap")
        sp_ap = self._offset(m, part[0], part[1], arm[0], arm[1], f"{name}_pa")
        sp_w = self._offset(m, part[0], part[1], worker[0], worker[1], f"{name}_pw")
        sp = Signal(range(self.n_part), name=f"{name}_sp")
        m.d.comb += sp.eq(sp_ap * self.n_arm + sp_w)
        return sa, sp

    # ------------------------------------------------------------------ the design
    def _blocks(self, m, reg):
        """The datapath blocks and the two tables' ports, wired to the latched inputs ``reg``."""
        w = self.q_bits
        m.submodules.prng_arm = prng_a = PRNG()
        m.submodules.prng_part = prng_p = PRNG()
        m.submodules.eps = eps = EpsilonSchedule()
        m.submodules.arg_arm = arg_a = RowArgmax(4, w)
        m.submodules.arg_part = arg_p = RowArgmax(4, w)
        m.submodules.move_arm = mv_a = CoordUnit(self.rows, self.cols, 4)
        m.submodules.move_part = mv_p = CoordUnit(self.rows, self.cols, 4)
        m.submodules.upd_arm = up_a = QUpdate(w)
        m.submodules.upd_part = up_p = QUpdate(w)
        m.submodules.q_arm = q_arm = Memory(shape=self.row_layout, depth=self.n_arm, init=[])
        m.submodules.q_part = q_part = Memory(shape=self.row_layout, depth=self.n_part, init=[])
        rd_a, rd_p = q_arm.read_port(transparent_for=()), q_part.read_port(transparent_for=())
        wr_a, wr_p = q_arm.write_port(granularity=1), q_part.write_port(granularity=1)
        host_a, host_p = q_arm.read_port(domain="comb"), q_part.read_port(domain="comb")
        m.d.comb += [host_a.addr.eq(self.arm_addr), self.arm_data.eq(host_a.data),
                     host_p.addr.eq(self.part_addr), self.part_data.eq(host_p.data)]

        s = reg["seed"] ^ AGENT_SEED_XOR
        m.d.comb += [
            prng_a.seed.eq(reg["seed"]), prng_p.seed.eq(Mux(s == 0, AGENT_SEED_XOR, s)),
            eps.e0.eq(reg["eps0"]), eps.e_min.eq(reg["eps_min"]), eps.decay_q.eq(reg["decay"]),
            arg_a.row.eq(rd_a.data), arg_p.row.eq(rd_p.data),
            up_a.alpha.eq(reg["alpha_arm"]), up_a.gamma.eq(reg["gamma_arm"]),
            up_p.alpha.eq(reg["alpha_part"]), up_p.gamma.eq(reg["gamma_part"]),
        ]
        return SimpleNamespace(prng_a=prng_a, prng_p=prng_p, eps=eps, arg_a=arg_a, arg_p=arg_p, mv_a=mv_a,
                               mv_p=mv_p, up_a=up_a, up_p=up_p, rd_a=rd_a, rd_p=rd_p, wr_a=wr_a, wr_p=wr_p)

    def _registers(self, m):
        """The FSM's registers (positions, worker, counters, the step's latched values)."""
        w, rb, cb = self.q_bits, self.mm.row_bits, self.mm.col_bits
        arm_a, arm_b = Signal(rb, name="arm_a"), Signal(cb, name="arm_b")
        part_a, part_b = Signal(rb, name="part_a"), Signal(cb, name="part_b")
        wk_a, wk_b = Signal(rb, name="wk_a"), Signal(cb, name="wk_b")
        episode = Signal(self.episode_bits)
        moves = Signal(self.step_bits)
        draws = Signal(range(START_DRAWS + 1))
        rbits = return_bits(w, self.step_bits)
        ret_a, ret_p = Signal(signed(rbits)), Signal(signed(rbits))
        sa_r, sp_r = Signal(range(self.n_arm)), Signal(range(self.n_part))
        ca_r, cp_r = Signal(2), Signal(2)
        qa_old, qp_old = Signal(signed(w)), Signal(signed(w))
        rho_a, rho_p = Signal(signed(w)), Signal(signed(w))
        caught_r, reached_r = Signal(), Signal()
        saturated = Signal()
        m.d.comb += self.saturated.eq(saturated)
        return SimpleNamespace(arm_a=arm_a, arm_b=arm_b, part_a=part_a, part_b=part_b, wk_a=wk_a, wk_b=wk_b,
                               episode=episode, moves=moves, draws=draws, ret_a=ret_a, ret_p=ret_p, sa_r=sa_r,
                               sp_r=sp_r, ca_r=ca_r, cp_r=cp_r, qa_old=qa_old, qp_old=qp_old, rho_a=rho_a,
                               rho_p=rho_p, caught_r=caught_r, reached_r=reached_r, saturated=saturated)

    def _move(self, m, reg, b, r):
        """MOVE's combinational logic: choose, move, test, reset, reward, and both s' indices."""
        rb, cb = self.mm.row_bits, self.mm.col_bits
        arm_start, part_start = self.cfg.arm_start, self.cfg.part_start
        prng_a, prng_p, eps, arg_a, arg_p, mv_a, mv_p = b.prng_a, b.prng_p, b.eps, b.arg_a, b.arg_p, b.mv_a, b.mv_p
        arm_a, arm_b, part_a, part_b, wk_a, wk_b = r.arm_a, r.arm_b, r.part_a, r.part_b, r.wk_a, r.wk_b
        e, ra, rp = eps.e, prng_a.next, prng_p.next
        ca, cp = Signal(2, name="ca"), Signal(2, name="cp")
        m.d.comb += [
            ca.eq(Mux(ra[:16] < e, ra[16:18], arg_a.argmax)), cp.eq(Mux(rp[:16] < e, rp[16:18], arg_p.argmax)),
            mv_a.a.eq(arm_a), mv_a.b.eq(arm_b), mv_a.action.eq(ca),
            mv_p.a.eq(part_a), mv_p.b.eq(part_b), mv_p.action.eq(cp),
        ]
        na_a, na_b = Mux(mv_a.bump, arm_a, mv_a.ta), Mux(mv_a.bump, arm_b, mv_a.tb)
        np_a, np_b = Mux(mv_p.bump, part_a, mv_p.ta), Mux(mv_p.bump, part_b, mv_p.tb)
        reached, caught = Signal(name="reached"), Signal(name="caught")
        arm_hit, part_hit = Signal(name="arm_hit"), Signal(name="part_hit")
        fa_a, fa_b = Signal(rb, name="fa_a"), Signal(cb, name="fa_b")   # after the resets
        fp_a, fp_b = Signal(rb, name="fp_a"), Signal(cb, name="fp_b")
        m.d.comb += [
            reached.eq((np_a == wk_a) & (np_b == wk_b)), caught.eq((na_a == np_a) & (na_b == np_b)),
            arm_hit.eq(self._is_obstacle(na_a, na_b)), part_hit.eq(self._is_obstacle(np_a, np_b)),
            fa_a.eq(Mux(arm_hit, arm_start[0], na_a)), fa_b.eq(Mux(arm_hit, arm_start[1], na_b)),
            fp_a.eq(Mux(part_hit, part_start[0], np_a)), fp_b.eq(Mux(part_hit, part_start[1], np_b)),
        ]
        sa_next, sp_next = self._states(m, (fa_a, fa_b), (fp_a, fp_b), (wk_a, wk_b), "next")
        rew_a = Mux(arm_hit, reg["arm_r_obstacle"], Mux(caught, reg["arm_r_goal"], reg["arm_r_step"]))
        rew_p = Mux(part_hit, reg["part_r_obstacle"],
                    Mux(caught, reg["part_r_wall"], Mux(reached, reg["part_r_goal"], reg["part_r_step"])))
        return SimpleNamespace(ca=ca, cp=cp, caught=caught, reached=reached, fa_a=fa_a, fa_b=fa_b, fp_a=fp_a,
                               fp_b=fp_b, sa_next=sa_next, sp_next=sp_next, rew_a=rew_a, rew_p=rew_p)

    def _record(self, m, r, load, moves_next):
        """The ``results`` register (valid and payload registers; a taken record empties it): with ``load``
        it takes the record of the episode ending in this UPDATE cycle."""
        res = self.results
        m.d.sync += res.valid.eq(load | (res.valid & ~res.ready))
        outcome = Mux(r.caught_r, OUTCOME_CAUGHT, Mux(r.reached_r, OUTCOME_REACHED, OUTCOME_OUT))
        with m.If(load):
            m.d.sync += [res.payload.episode.eq(r.episode), res.payload.outcome.eq(outcome),
                         res.payload.moves.eq(moves_next), res.payload.worker_a.eq(r.wk_a),
                         res.payload.worker_b.eq(r.wk_b), res.payload.arm_return.eq(r.ret_a + r.rho_a),
                         res.payload.part_return.eq(r.ret_p + r.rho_p)]

    # ------------------------------------------------------------------ the design
    def elaborate(self, platform):
        m = Module()
        rb, cb = self.mm.row_bits, self.mm.col_bits
        arm_start, part_start = self.cfg.arm_start, self.cfg.part_start

        # run-time inputs, latched at start
        reg = {name: Signal.like(getattr(self, name), name=f"cfg_{name}") for name in self.inputs()}
        with m.If(self.start):
            m.d.sync += [reg[name].eq(getattr(self, name)) for name in self.inputs()]
        b, r = self._blocks(m, reg), self._registers(m)
        prng_a, prng_p, eps, arg_a, arg_p, up_a, up_p = b.prng_a, b.prng_p, b.eps, b.arg_a, b.arg_p, b.up_a, b.up_p
        rd_a, rd_p, wr_a, wr_p = b.rd_a, b.rd_p, b.wr_a, b.wr_p
        arm_a, arm_b, part_a, part_b, wk_a, wk_b = r.arm_a, r.arm_b, r.part_a, r.part_b, r.wk_a, r.wk_b
        episode, moves, draws, ret_a, ret_p, saturated = r.episode, r.moves, r.draws, r.ret_a, r.ret_p, r.saturated
        sa_r, sp_r, ca_r, cp_r, qa_old, qp_old = r.sa_r, r.sp_r, r.ca_r, r.cp_r, r.qa_old, r.qp_old
        rho_a, rho_p, caught_r, reached_r = r.rho_a, r.rho_p, r.caught_r, r.reached_r

        # the indices of the registered positions (READ: s; UPDATE: s')
        sa_now, sp_now = self._states(m, (arm_a, arm_b), (part_a, part_b), (wk_a, wk_b), "now")
        mv = self._move(m, reg, b, r)
        ra = prng_a.next

        # UPDATE: m, the two updates, the episode's end
        ends = caught_r | reached_r
        moves_next = Signal(self.step_bits, name="moves_next")
        episode_end = Signal(name="episode_end")
        stall = Signal(name="stall")
        m.d.comb += [
            moves_next.eq(moves + 1), episode_end.eq(ends | (moves_next == reg["max_moves"])),
            stall.eq(episode_end & self.results.valid & ~self.results.ready),
            up_a.q_old.eq(qa_old), up_a.rho.eq(rho_a), up_a.m.eq(Mux(ends, 0, arg_a.max)),
            up_p.q_old.eq(qp_old), up_p.rho.eq(rho_p), up_p.m.eq(Mux(ends, 0, arg_p.max)),
            wr_a.addr.eq(sa_r), wr_p.addr.eq(sp_r),
            wr_a.data.eq(Cat(*[up_a.new] * 4)), wr_p.data.eq(Cat(*[up_p.new] * 4)),
        ]
        load = Signal(name="load_record")
        self._record(m, r, load, moves_next)
        res = self.results

        def new_episode():
            return [arm_a.eq(arm_start[0]), arm_b.eq(arm_start[1]), part_a.eq(part_start[0]),
                    part_b.eq(part_start[1]), moves.eq(0), ret_a.eq(0), ret_p.eq(0), draws.eq(0)]

        with m.FSM(name="conveyor"):
            with m.State("IDLE"):
                with m.If(self.start):
                    m.next = "INIT"
            with m.State("INIT"):
                m.d.comb += [self.busy.eq(1), prng_a.load.eq(1), prng_p.load.eq(1), eps.load.eq(1)]
                m.d.sync += [episode.eq(0), saturated.eq(0), *new_episode()]
                m.next = "DRAW"
            with m.State("DRAW"):
                m.d.comb += [self.busy.eq(1), prng_a.advance.eq(1)]
                da = Signal(rb, name="draw_a")
                db = Signal(cb, name="draw_b")
                m.d.comb += [da.eq((ra[16:32] * reg["worker_rows"]) >> 16),
                             db.eq((ra[0:16] * reg["worker_cols"]) >> 16)]
                allowed = (~self._is_obstacle(da, db) & ~((da == part_start[0]) & (db == part_start[1]))
                           & ~((da == arm_start[0]) & (db == arm_start[1])))
                m.d.sync += draws.eq(draws + 1)
                with m.If(allowed):
                    m.d.sync += [wk_a.eq(da), wk_b.eq(db)]
                    m.next = "READ"
                with m.Elif(draws == START_DRAWS - 1):
                    m.d.sync += [wk_a.eq(reg["worker_a"]), wk_b.eq(reg["worker_b"])]
                    m.next = "READ"
            with m.State("READ"):
                m.d.comb += [self.busy.eq(1), rd_a.addr.eq(sa_now), rd_p.addr.eq(sp_now)]
                m.d.sync += [sa_r.eq(sa_now), sp_r.eq(sp_now)]
                m.next = "MOVE"
            with m.State("MOVE"):
                m.d.comb += [self.busy.eq(1), rd_a.addr.eq(mv.sa_next), rd_p.addr.eq(mv.sp_next)]
                m.d.sync += [
                    ca_r.eq(mv.ca), cp_r.eq(mv.cp), qa_old.eq(rd_a.data[mv.ca]), qp_old.eq(rd_p.data[mv.cp]),
                    rho_a.eq(mv.rew_a), rho_p.eq(mv.rew_p), caught_r.eq(mv.caught), reached_r.eq(mv.reached),
                    arm_a.eq(mv.fa_a), arm_b.eq(mv.fa_b), part_a.eq(mv.fp_a), part_b.eq(mv.fp_b),
                ]
                m.next = "UPDATE"
            with m.State("UPDATE"):
                m.d.comb += [self.busy.eq(1), rd_a.addr.eq(sa_now), rd_p.addr.eq(sp_now)]
                with m.If(~stall):
                    m.d.comb += [wr_a.en.eq(1 << ca_r), wr_p.en.eq(1 << cp_r),
                                 prng_a.advance.eq(1), prng_p.advance.eq(1)]
                    m.d.sync += [saturated.eq(saturated | up_a.clamped | up_p.clamped), moves.eq(moves_next),
                                 ret_a.eq(ret_a + rho_a), ret_p.eq(ret_p + rho_p)]
                    with m.If(episode_end):
                        m.d.comb += [load.eq(1), eps.decay.eq(1)]
                        m.d.sync += [episode.eq(episode + 1), *new_episode()]
                        with m.If(episode + 1 == reg["episodes"]):
                            m.next = "DONE"
                        with m.Else():
                            m.next = "DRAW"
                    with m.Else():
                        m.next = "READ"
            with m.State("DONE"):
                m.d.comb += [self.done.eq(~res.valid), self.busy.eq(res.valid)]
                with m.If(self.start):
                    m.next = "INIT"
        return m
