"""PipelinedLearner: Q-learning with its table in block RAM, a step per cycle, the update in its own
pipeline; exact (an interlock) or lagged by the pipeline's depth (docs/spec.md sections 9.8 and 9.9)."""

from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from qaccel import record
from qaccel.actions import action_set
from qaccel.learnconfig import FRACTION_BITS
from qaccel.memmap import MemMap
from qaccel.prng import EPSILON_BITS
from qaccel.runconfig import DEFAULT_COUNTER_BITS
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS, Tile

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.env_sram import EnvSRAM
from gateware.blocks.epsilon_greedy import EpsilonGreedy
from gateware.blocks.pipelined_sarsa import drive_sarsa, sarsa_bootstrap, sarsa_hazard, sarsa_p1_ready
from gateware.blocks.pipelined_starts import add_start_draws, drive_start_draws
from gateware.blocks.pipelined_trace import pipelined_trace_signature
from gateware.blocks.prng import PRNG
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.slip import Slip
from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.learn.pipelined_ties import add_tie_break, tie_choice
from gateware.learn.pipelined_walls import drive_wall_registers, wall_cycle
from gateware.learn.q_update import (drive_bootstrap, drive_diff, drive_difference, drive_new_value,
                                     drive_saturate, drive_step)
from gateware.learn.row_argmax import RowArgmax
from gateware.learn.stand_ins import STAND_INS, EnvSRAMStandIn, TableRAMStandIn
from gateware.learn.table_ram import TableRAM

#: The update pipeline's depths S (``stages``): P1 then 2 or 4 arithmetic stages. Its lag (docs/spec.md
#: 9.8) is S: a step's value is written when the S-th step after it is taken, so the next one sees it.
#: ``lagged`` = 1 runs it; ``lagged`` = 0 is exact (D = 0).
STAGES = (3, 5)
DEFAULT_STAGES = STAGES[0]

#: The lags (docs/spec.md 9.8) the designs run: 0 (exact; on the 3-stage design) and each depth S.
LAGS = (0, *STAGES)


def stages_for(lag):
    """The depth of the design a run with ``lag`` uses: the lag itself, or 3 for exact mode."""
    return lag if lag in STAGES else DEFAULT_STAGES


def check_lag(lag):
    """ValueError unless a pipelined learner runs ``lag`` (:data:`LAGS`)."""
    if lag not in LAGS:
        raise ValueError(f"the pipelined learner runs lag {' or '.join(map(str, LAGS))}, not {lag}")

#: What P2 .. PS hold, by depth (P1 holds the step's state, action, Q[s][c], the row's max, the bump).
STAGE_DATA = {3: [(), ("m", "rho"), ("diff",)], 5: [(), ("m", "rho"), ("boot", "rho"), ("diff",), ("step",)]}


class PipelinedLearner(wiring.Component):
    """Fixed-point Q-learning (docs/spec.md section 9) with the Q table and the environment in
    synchronous single-read, single-write RAM, one step per cycle where nothing waits.

    The step loop holds only the row read, a parallel argmax, epsilon (the PRNG drawn ahead), the
    slip and the move; the update runs behind it in three stages: P1 takes the bootstrap value m
    (the maximum of the landing row, which the loop reads next anyway) and the reward (the landing
    tile), P2 multiplies by gamma, P3 by alpha, saturates and writes the entry. The row of the
    start cell is kept in a register (written through), so a new episode starts in the cycle after
    the last one's end without a read. Section 9.9 gives the timing; in short:

    - ``lagged`` = 0 (exact, section 9.2 bit for bit): a step whose row has an update in P1 .. PS
      waits (a *stall* cycle), and so does P1 when its landing row has an older update in flight;
      a bump (s' = s) takes m from the row in hand (read before its own update).
    - ``lagged`` = 1 (``--lag S``, section 9.8 with D = S, the depth below): nothing waits; the
      pipeline moves only when a step is taken, so D counts steps.

    Parameters
    ----------
    rows, cols : int
        Grid size, 1..256 each.
    n_actions : int
        4 or 8.
    q_bits : int
        W (2..32).
    episode_bits, step_bits : int
        Counter widths (default 8).
    env_init : list of int, optional
        The environment SRAM in address order.
    q_init : list of list of int, optional
        Initial Q rows in address order (default: no initial contents; zero in simulation).
    trace : bool
        Include the ``trace`` outputs.
    stages : int
        S, the update pipeline's depth: 3 (default: P2 computes t - Q[s][c], P3 the new value) or 5
        (P2 gamma * m, P3 t - Q[s][c], P4 alpha * (t - Q[s][c]), P5 the new value: a shorter clock, a
        longer wait). The lag of lagged mode is S.
    stand_ins : set of str
        Memory blocks to synthesise as macro stand-ins (:mod:`gateware.learn.stand_ins`): any of
        ``"q_ram"`` (:class:`~gateware.learn.stand_ins.TableRAMStandIn`) and ``"env_sram"``
        (:class:`~gateware.learn.stand_ins.EnvSRAMStandIn`); for synthesis only (they do not store
        the table or the map). Default none: the real memories.
    walls : bool
        The walls form (docs/spec.md 11.1; for a map with walls, or R_W other than R_T): 3-bit tiles
        (``env_wr`` and the environment RAM) and the input ``r_wall``; a move into ``W`` is blocked,
        at the cost of one stall cycle (:mod:`gateware.learn.pipelined_walls`). The trace's ``a``,
        ``b`` of a blocked move are the wall's cell. Default False: the design without walls.
    random_ties : bool
        ``--ties random`` (docs/spec.md 11.3), a build parameter only (no run-time input): a step that
        does not explore takes the j-th maximal action of its row (as the argmax sees it, the forward
        patch applied) by a :class:`~gateware.learn.tie_break.TieBreak` per candidate
        (:mod:`gateware.learn.pipelined_ties`); the timing is unchanged. Default False: the lowest
        code, the design without it.
    random_starts : bool
        ``--starts random`` (docs/spec.md 11.2) with the input ``random_starts`` (``In(1)``, latched at ``start``):
        draws before each episode's first step (:mod:`gateware.blocks.pipelined_starts`). Default False.
    single_port : bool
        The single-port form (docs/spec.md 9.9, "The single-port form"; iCE40 SPRAM, which has one
        port): the Q table's read and write share one address, so a cycle with a write reads no row
        and the cycle after it is a *port cycle* (no step is taken; lagged, nothing moves; exact, P1
        waits unless its m needs no row). Default False: the read and the write apart.
    sarsa : bool
        SARSA (``--algo sarsa``, docs/spec.md 9.9 "SARSA"), exact only (``lagged`` ignored), a build parameter
        (:mod:`gateware.blocks.pipelined_sarsa`). Default False: Q-learning, the design without it.

    Members
    -------
    episodes, max_steps, start_a, start_b, seed, slippery, alpha, gamma, eps0, eps_min, decay,
    r_step, r_obstacle, r_goal, start, busy, done, wr_ignored, saturated, env_wr, q_wr, results :
        As for :class:`~gateware.learn.learner.QLearner` (learning only: no ``mode``; SARSA is the parameter ``sarsa``).
    lagged : ``In(1)``
        0 exact, 1 lagged (D = S); latched at ``start``.
    r_wall : ``In(W)``, only with ``walls``
        R_W, the reward of every blocked move (a wall or the grid's edge); latched at ``start``.
    q_rd : ``Out(memory.ReadPort.Signature(...))``
        Host read-back while idle: ``q_rd.data`` one cycle after ``q_rd.addr`` (a block RAM read).
    trace : ``Out(pipelined_trace_signature(...))``
        Per cycle: the step taken (``valid`` ... ``executed``), a ``stall``, the write of PS.

    ``SYNTH_BOOTH``: the ASIC flow maps its two update multipliers as Booth multipliers with an adder
    tree (Yosys ``synth -booth``; :func:`qaccel.synth.asic.asic_script`), the shallower form.

    Timing
    ------
    Cycle 0 has ``start`` = 1. With an always-ready consumer, step k of the run is taken in cycle
    k + 1 + (stalls before it); a lagged run without stalls is done in cycle steps + S + 3 (section
    9.9 gives the count in general).
    """

    SYNTH_BOOTH = True

    def __init__(self, rows, cols, n_actions, q_bits, *, episode_bits=DEFAULT_COUNTER_BITS,
                 step_bits=DEFAULT_COUNTER_BITS, env_init=None, q_init=None, trace=True, stages=DEFAULT_STAGES,
                 stand_ins=frozenset(), walls=False, random_ties=False, single_port=False, random_starts=False,
                 sarsa=False):
        if stages not in STAGES:
            raise ValueError(f"PipelinedLearner stages: expected one of {STAGES}, got {stages!r}")
        self.stages = stages
        self.stand_ins = frozenset(stand_ins)
        if not self.stand_ins <= set(STAND_INS):
            raise ValueError(f"PipelinedLearner stand_ins: expected a set of {', '.join(STAND_INS)}, "
                             f"got {sorted(map(str, self.stand_ins))}")
        if not (1 <= rows <= 256 and 1 <= cols <= 256):
            raise ValueError(f"PipelinedLearner: grid {rows}x{cols}; expected 1..256 rows and columns")
        if not isinstance(q_bits, int) or not 2 <= q_bits <= 32:
            raise ValueError(f"PipelinedLearner q_bits: expected 2..32, got {q_bits!r}")
        self.rows, self.cols = rows, cols
        self.memmap = mm = MemMap(rows, cols)
        self.actions = action_set(n_actions)
        self.n_actions, self.q_bits = n_actions, q_bits
        self.word_bits = self.actions.bits + q_bits     # a policy word (9.3), which the host forms from the table
        self.episode_bits, self.step_bits = episode_bits, step_bits
        self.env_init, self.q_init = env_init, q_init
        self.has_trace = bool(trace)
        self.walls = bool(walls)
        self.random_ties, self.sarsa = bool(random_ties), bool(sarsa)
        self.single_port, self.exploring_starts = bool(single_port), bool(random_starts)   # random_starts: the port
        if self.single_port and "q_ram" in self.stand_ins:
            raise ValueError("PipelinedLearner: single_port has no q_ram stand-in (an SPRAM is not a macro)")
        self.tile_bits = WALL_TILE_BITS if self.walls else TILE_BITS
        self.record_layout = record.layout(episode_bits, step_bits)
        self.row_layout = data.ArrayLayout(signed(q_bits), n_actions)
        ab = mm.addr_bits
        members = {
            "episodes": In(episode_bits), "max_steps": In(step_bits),
            "start_a": In(mm.row_bits), "start_b": In(mm.col_bits),
            "alpha": In(FRACTION_BITS), "gamma": In(FRACTION_BITS),
            "eps0": In(EPSILON_BITS), "eps_min": In(EPSILON_BITS), "decay": In(FRACTION_BITS),
            "r_step": In(q_bits), "r_obstacle": In(q_bits), "r_goal": In(q_bits),
            "seed": In(32), "slippery": In(1), "lagged": In(1), "start": In(1),
            "busy": Out(1), "done": Out(1), "wr_ignored": Out(1), "saturated": Out(1),
            "env_wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.tile_bits)),
            "q_wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.row_layout)),
            "q_rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.row_layout)),
            "results": Out(stream.Signature(self.record_layout)),
        }
        if self.walls:
            members["r_wall"] = In(q_bits)
        members.update({"random_starts": In(1)} if self.exploring_starts else {})
        if self.has_trace:
            members["trace"] = Out(pipelined_trace_signature(mm, n_actions, q_bits, episode_bits, step_bits))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        e = self._blocks(m)
        self._registers(m, e)
        if self.exploring_starts:
            add_start_draws(m, e, self.rows, self.cols, self.q_bits)
        self._step(m, e)
        self._episode_end(m, e)
        self._interlock(m, e)
        self._update(m, e)
        self._control(m, e)
        self._memories(m, e)
        self._outputs(m, e)
        if self.exploring_starts:
            drive_start_draws(m, e, self.random_starts)
        if self.sarsa:
            drive_sarsa(m, e)
        return m

    def _blocks(self, m):
        mm, w, n = self.memmap, self.q_bits, self.n_actions
        e = SimpleNamespace(mm=mm, w=w, n=n, abits=self.actions.bits)
        qram = TableRAMStandIn if "q_ram" in self.stand_ins else TableRAM
        env = EnvSRAMStandIn if "env_sram" in self.stand_ins else EnvSRAM
        port_kw = {"single_port": True} if self.single_port else {}
        m.submodules.q_ram = e.qram = qram(self.rows, self.cols, n, w, self.q_init, **port_kw)
        wall_kw = {"tile_bits": WALL_TILE_BITS} if self.walls else {}
        m.submodules.env_sram = e.env = env(self.rows, self.cols, self.env_init, sync_read=True, **wall_kw)
        m.submodules.boot_max = e.bmax = RowArgmax(n, w)
        m.submodules.epsilon_schedule = e.eps = EpsilonSchedule(two_cycle=True)
        m.submodules.prng = e.prng = PRNG()
        # the step from the landing cell, and the step from the start cell (the episode ended); each
        # computes the move of every action it may choose (slip, coordinate unit) beside the argmax
        e.cand = []
        for prefix in ("", "start_"):
            k = SimpleNamespace(amax=RowArgmax(n, w, parallel=True, forward=not prefix), egreedy=EpsilonGreedy(n),
                                slips=[Slip(n) for _ in range(n)],
                                cus=[CoordUnit(self.rows, self.cols, n) for _ in range(n)])
            m.submodules[prefix + "step_argmax"] = k.amax
            m.submodules[prefix + "policy"] = k.egreedy
            for j in range(n):
                m.submodules[f"{prefix}slip_{j}"] = k.slips[j]
                m.submodules[f"{prefix}coord_unit_{j}"] = k.cus[j]
            if self.random_ties:
                add_tie_break(m, prefix, k, n, w)
            e.cand.append(k)
        return e

    def _registers(self, m, e):
        mm, w, abits = e.mm, e.w, e.abits
        ab = mm.addr_bits
        e.cfg = {name: Signal.like(getattr(self, name), name=f"cfg_{name}") for name in (
            "episodes", "max_steps", "start_a", "start_b", "alpha", "gamma", "eps_min", "decay",
            "r_step", "r_obstacle", "r_goal", "slippery", "lagged", *(("r_wall",) if self.walls else ()))}
        e.running, e.flushing, e.started = Signal(), Signal(), Signal()
        e.wr_ignored, e.saturated = Signal(), Signal()
        e.land = Signal(ab)              # the cell the last step landed on: the RAMs' address while running
        e.last = Signal()                # a step was taken whose episode end is not yet decided
        e.last_cut = Signal()            # ... and it reached the step limit
        e.ep_first = Signal()            # the next step begins an episode
        e.run_first = Signal()           # ... and the run: its row comes from the RAM, not start_row
        e.steps = Signal(self.step_bits)
        e.episode = Signal(self.episode_bits)
        e.start_row = Signal(self.row_layout)
        # the update pipeline: P1 (waits for m and the reward), P2 .. PS (PS writes); the data each holds
        widths = {"m": w, "rho": w, "boot": w, "diff": w + 2, "step": w + 2}
        e.p = [SimpleNamespace(valid=Signal(name=f"p{i}_valid"), s=Signal(ab, name=f"p{i}_s"),
                               c=Signal(abits, name=f"p{i}_c"), q=Signal(signed(w), name=f"p{i}_q"),
                               data={k: Signal(signed(widths[k]), name=f"p{i}_{k}") for k in STAGE_DATA[self.stages][i - 1]})
               for i in range(1, self.stages + 1)]
        e.p1_rmax, e.p1_bump = Signal(signed(w)), Signal()
        busy = Signal()
        m.d.comb += busy.eq(e.running | self.results.valid)
        e.busy = busy
        e.accept = Signal()
        m.d.comb += e.accept.eq(self.start & ~busy)
        e.row_ok = None                  # single port: the RAM's row is this cycle's (no write last cycle)
        if self.single_port:
            e.row_ok = Signal(init=1, name="row_ok")
            m.d.sync += e.row_ok.eq(~e.qram.wr.en.any())

    def _step(self, m, e):
        """The step of this cycle: from the landing cell, or (a new episode) from the start cell. Both
        are computed, each from registers (the RAM's row, the start row register), and the landing
        tile, which decides between them, selects only their results."""
        mm, cfg = e.mm, e.cfg
        e.start_addr = Signal(mm.addr_bits)
        m.d.comb += e.start_addr.eq(Cat(cfg["start_b"], cfg["start_a"]))
        e.new_ep = Signal()              # this cycle's step begins an episode
        e.end_now = Signal()             # the last step ended its episode (decided here)
        e.tile = Signal(self.tile_bits)  # the landing cell's tile
        m.d.comb += e.tile.eq(e.env.rd.data)
        e.terminal = Signal()
        e.wall = wall_cycle(m, e) if self.walls else None
        end_now = e.running & e.last & (e.terminal | e.last_cut)
        m.d.comb += [e.terminal.eq((e.tile == int(Tile.O)) | (e.tile == int(Tile.E))),
                     e.end_now.eq(end_now if e.wall is None else end_now & ~e.wall),
                     e.new_ep.eq(e.ep_first | e.end_now)]
        e.ram_row = e.qram.rd.data       # the row at ``land`` (the landing row)
        first_row = Signal(self.row_layout)  # an episode's first row: the register, or the RAM at the run's start
        m.d.comb += first_row.eq(Mux(e.run_first, e.ram_row.as_value(), e.start_row.as_value()))
        # the first episode's first step (ep_first without end_now) runs with e; a later one with e_next
        first_eps = Mux(e.ep_first, e.eps.e, e.eps.e_next)
        steps = [self._candidate(m, e, c, s, row, eps) for c, s, row, eps in (
            (e.cand[0], e.land, e.ram_row, e.eps.e), (e.cand[1], e.start_addr, first_row, first_eps))]
        e.s, e.c, e.x, e.s2, e.q_c, e.rmax, e.bump = (Signal.like(sig, name=f"step_{name}") for name, sig in zip(
            ("s", "c", "x", "s2", "q_c", "rmax", "bump"), steps[0]))
        for sig, here, first in zip((e.s, e.c, e.x, e.s2, e.q_c, e.rmax, e.bump), steps[0], steps[1]):
            m.d.comb += sig.eq(Mux(e.new_ep, first, here))
        e.new_steps = Signal(self.step_bits)
        m.d.comb += e.new_steps.eq(Mux(e.new_ep, 1, e.steps + 1))

    def _candidate(self, m, e, k, s, row, eps):
        """One candidate step from state ``s`` with ``row`` and threshold ``eps`` on the blocks ``k``:
        (s, chosen, executed, landing state, Q[s][chosen], max of the row, bump). The move of each
        action j (its slip, its target) is computed from registers beside the argmax; the chosen
        action selects one."""
        cb, r, n = e.mm.col_bits, e.prng.next, e.n
        rowv = Signal(self.row_layout)
        m.d.comb += rowv.eq(row)
        if k.amax.forward:               # the RAM's row before its patch: the argmax applies it
            q = e.qram
            m.d.comb += [k.amax.row.eq(q.raw), k.amax.fw_value.eq(q.fw_value), k.amax.fw_hit.eq(q.fw_hit)]
        else:
            m.d.comb += k.amax.row.eq(rowv)
        # the greedy choice: the argmax's winner, or with random ties the tie break of the same row
        greedy, onehot = tie_choice(m, k, rowv, r) if self.random_ties else (k.amax.argmax, k.amax.onehot)
        m.d.comb += [
            k.egreedy.r.eq(r), k.egreedy.epsilon.eq(eps), k.egreedy.policy_action.eq(greedy),
        ]
        # the chosen action one-hot: the random one when exploring, else the greedy one; it selects
        # the precomputed move directly (no encoding and decoding on the step's path)
        sel = Signal(n)
        rand = r[16:16 + e.abits]
        m.d.comb += sel.eq(Mux(k.egreedy.explore, Cat(*[rand == j for j in range(n)]), onehot))
        x, s2, bump = Signal(e.abits), Signal(e.mm.addr_bits), Signal()
        for j in range(n):
            slip, cu = k.slips[j], k.cus[j]
            m.d.comb += [slip.r.eq(r), slip.enable.eq(e.cfg["slippery"]), slip.action_in.eq(j),
                         cu.a.eq(s[cb:]), cu.b.eq(s[:cb]), cu.action.eq(slip.action)]
            x, s2, bump = (x | Mux(sel[j], slip.action, 0), s2 | Mux(sel[j], Mux(cu.bump, s, Cat(cu.tb, cu.ta)), 0),
                           bump | (sel[j] & cu.bump))
        c = k.egreedy.action
        return s, c, x, s2, rowv[c], k.amax.max, bump

    def _episode_end(self, m, e):
        """The end of an episode, decided in the cycle after its last step from the landing tile."""
        e.record_free = Signal()
        e.do_end = Signal()              # the episode ends now: its record is loaded
        e.last_ep = Signal()
        m.d.comb += [e.record_free.eq(~self.results.valid | self.results.ready),
                     e.do_end.eq(e.end_now & e.record_free & e.eps.ready),
                     e.last_ep.eq(e.episode + 1 == e.cfg["episodes"])]
        drive_record_register(m, self.results, e.do_end, e.episode, e.tile, e.steps, e.tile == int(Tile.E))

    def _interlock(self, m, e):
        """Whether a step is taken, and how the update pipeline moves (exact or lagged)."""
        p1 = e.p[0]
        lagged = e.cfg["lagged"]
        want = Signal()                  # a step is due and nothing but the interlock holds it
        due = e.running & ~e.flushing & (~e.end_now | e.do_end) & ~(e.do_end & e.last_ep)
        due = due if e.wall is None else due & ~e.wall
        due = due & ~e.draw_block if self.exploring_starts else due
        m.d.comb += want.eq(due if e.row_ok is None else due & e.row_ok)
        hazard = Signal()                # exact: this step's row has an update in flight
        in_flight = sarsa_hazard(m, e) if self.sarsa else Cat(*[st.valid & (st.s == e.s) for st in e.p]).any()
        m.d.comb += hazard.eq(in_flight)
        landing_clean = Signal()         # exact: no older update of the landing row in flight
        m.d.comb += landing_clean.eq(~Cat(*[st.valid & (st.s == e.land) for st in e.p[1:]]).any())
        p1_ready = Signal()              # exact: P1 has its m
        ready = e.terminal | e.p1_bump | (landing_clean if e.row_ok is None else landing_clean & e.row_ok)
        ready = ready if e.wall is None else ~e.wall & (ready | e.p1_wall)
        m.d.comb += p1_ready.eq(sarsa_p1_ready(m, e, want & ~hazard, landing_clean) if self.sarsa else ready)
        go1 = Signal()                   # exact: P1 moves on
        m.d.comb += go1.eq(p1.valid & p1_ready)
        e.take, e.move1, e.move_rest = Signal(), Signal(), Signal()
        flush = e.flushing if e.row_ok is None else e.flushing & e.row_ok   # lagged: P1's m is a row read
        m.d.comb += [   # lagged: all move with a step (or the flush); exact: P2.. always, P1 once ready
            e.take.eq(Mux(lagged, want, want & ~hazard & (~p1.valid | go1))),
            e.move_rest.eq(Mux(lagged, want | flush, 1)),
            e.move1.eq(Mux(lagged, (want | flush) & p1.valid, go1)),
        ]
        e.stall = Signal()
        ends = e.end_now if e.wall is None else e.end_now | (e.wall & e.last_cut)   # the run's last step
        m.d.comb += e.stall.eq(e.running & ~e.flushing & ~e.take & ~(ends & e.last_ep))

    def _update(self, m, e):
        """P1 -> P2 -> ... -> PS -> the write: the update arithmetic of section 9.2, cut in 2 or 4 parts."""
        w, cfg, p = e.w, e.cfg, e.p
        m1 = Signal(signed(w))           # the bootstrap value
        rho = Signal(signed(w))
        bumped = e.p1_bump if e.wall is None else e.p1_bump | e.p1_wall    # s' = s
        by_tile = Mux(e.tile == int(Tile.E), cfg["r_goal"],
                      Mux(e.tile == int(Tile.O), cfg["r_obstacle"], cfg["r_step"]))
        m.d.comb += [
            e.bmax.row.eq(e.ram_row),
            m1.eq(sarsa_bootstrap(e) if self.sarsa else
                  Mux(e.terminal, 0, Mux(~cfg["lagged"] & bumped, e.p1_rmax, e.bmax.max))),
            rho.eq((by_tile if e.wall is None else Mux(bumped, cfg["r_wall"], by_tile)).as_signed()),
        ]
        e.m1, e.rho = m1, rho            # P1's m and reward (exploring starts hold them, lagged)
        gamma, alpha = Signal(signed(FRACTION_BITS + 1)), Signal(signed(FRACTION_BITS + 1))
        m.d.comb += [gamma.eq(cfg["gamma"]), alpha.eq(cfg["alpha"])]
        e.new, e.clamped = Signal(signed(w)), Signal()
        last = p[-1]
        if self.stages == 3:             # P2: t - q; P3: the new value
            inputs = [{"m": m1, "rho": rho},
                      {"diff": drive_difference(m, gamma, p[1].data["m"], p[1].data["rho"], p[1].q, w)}]
            drive_new_value(m, alpha, last.data["diff"], last.q, w, e.new, e.clamped)
        else:                            # P2: gamma m; P3: t - q; P4: alpha (t - q); P5: the new value
            inputs = [{"m": m1, "rho": rho},
                      {"boot": drive_bootstrap(m, gamma, p[1].data["m"], w), "rho": p[1].data["rho"]},
                      {"diff": drive_diff(m, p[2].data["rho"], p[2].data["boot"], p[2].q, w)},
                      {"step": drive_step(m, alpha, p[3].data["diff"], w)}]
            drive_saturate(m, last.q, last.data["step"], w, e.new, e.clamped)
        e.write = Signal()
        m.d.comb += e.write.eq(last.valid & e.move_rest)
        with m.If(e.move_rest):
            for i in range(len(p) - 1, 0, -1):
                src = p[i - 1]
                m.d.sync += [p[i].valid.eq(e.move1 if i == 1 else src.valid), p[i].s.eq(src.s),
                             p[i].c.eq(src.c), p[i].q.eq(src.q)]
                m.d.sync += [p[i].data[k].eq(v) for k, v in inputs[i - 1].items()]
        p1 = p[0]
        with m.If(e.take):
            m.d.sync += [p1.valid.eq(1), p1.s.eq(e.s), p1.c.eq(e.c), p1.q.eq(e.q_c),
                         e.p1_rmax.eq(e.rmax), e.p1_bump.eq(e.bump)]
        with m.Elif(e.move1):
            m.d.sync += p1.valid.eq(0)
        with m.If(e.write & e.clamped):
            m.d.sync += e.saturated.eq(1)

    def _control(self, m, e):
        """Start, steps, episode ends, the flush after the last episode."""
        cfg, eps, prng = e.cfg, e.eps, e.prng
        last = e.p[-1]
        m.d.comb += [
            prng.seed.eq(self.seed), prng.load.eq(e.accept), prng.advance.eq(e.take),
            eps.e0.eq(self.eps0), eps.load.eq(e.accept), eps.decay.eq(e.do_end),
            eps.e_min.eq(cfg["eps_min"]), eps.decay_q.eq(cfg["decay"]),   # latched at start
        ]
        with m.If(e.accept):
            m.d.sync += [e.running.eq(1), e.flushing.eq(0), e.started.eq(1), e.wr_ignored.eq(0),
                         e.saturated.eq(0), e.last.eq(0), e.ep_first.eq(1), e.run_first.eq(1),
                         e.episode.eq(0), e.steps.eq(0), e.land.eq(Cat(self.start_b, self.start_a)),
                         *[st.valid.eq(0) for st in e.p]]
            m.d.sync += [sig.eq(getattr(self, name)) for name, sig in e.cfg.items()]
        with m.If(e.do_end):
            m.d.sync += [e.last.eq(0), e.ep_first.eq(1), e.episode.eq(e.episode + 1)]
            with m.If(e.last_ep):
                m.d.sync += e.flushing.eq(1)
        with m.If(e.take):
            m.d.sync += [e.land.eq(e.s2), e.last.eq(1), e.last_cut.eq(e.new_steps == cfg["max_steps"]),
                         e.steps.eq(e.new_steps), e.ep_first.eq(0), e.run_first.eq(0)]
            with m.If(e.run_first):
                m.d.sync += e.start_row.eq(e.ram_row)
        if e.wall is not None:
            drive_wall_registers(m, e)
        with m.If(e.write & (last.s == e.start_addr)):  # the start row register is written through
            m.d.sync += e.start_row[last.c].eq(e.new)
        with m.If(e.flushing & ~Cat(*[st.valid for st in e.p]).any()):
            m.d.sync += [e.running.eq(0), e.flushing.eq(0)]

    def _memories(self, m, e):
        """The RAMs' read address (the step's landing cell, held while nothing is taken; the host's
        while idle) and their write ports (PS while running, the host while idle)."""
        qram, env, n = e.qram, e.env, e.n
        addr = Signal(e.mm.addr_bits)
        with m.If(e.accept):
            m.d.comb += addr.eq(Cat(self.start_b, self.start_a))
        with m.Elif(e.running):
            m.d.comb += addr.eq(Mux(e.take, e.s2, e.land if e.wall is None else Mux(e.wall, e.p[0].s, e.land)))
        with m.Else():
            m.d.comb += addr.eq(self.q_rd.addr)
        m.d.comb += [qram.rd.addr.eq(addr), env.rd.addr.eq(addr), env.rd.en.eq(1),
                     self.q_rd.data.eq(qram.rd.data)]
        last = e.p[-1]
        with m.If(e.write):
            m.d.comb += [qram.wr.addr.eq(last.s), qram.wr.en.eq(1 << last.c), qram.wr.data.eq(Cat(*([e.new] * n)))]
        with m.Elif(~e.busy):
            m.d.comb += [qram.wr.addr.eq(self.q_wr.addr), qram.wr.data.eq(self.q_wr.data),
                         qram.wr.en.eq(Mux(self.q_wr.en, (1 << n) - 1, 0))]
        m.d.comb += [env.wr.addr.eq(self.env_wr.addr), env.wr.data.eq(self.env_wr.data),
                     env.wr.en.eq(self.env_wr.en & ~e.busy)]
        with m.If(e.busy & (self.env_wr.en | self.q_wr.en)):
            m.d.sync += e.wr_ignored.eq(1)

    def _outputs(self, m, e):
        m.d.comb += [self.busy.eq(e.busy), self.done.eq(e.started & ~e.busy), self.wr_ignored.eq(e.wr_ignored),
                     self.saturated.eq(e.saturated)]
        if self.has_trace:
            tr, cb, last = self.trace, e.mm.col_bits, e.p[-1]
            m.d.comb += [
                tr.valid.eq(e.take), tr.episode.eq(Mux(e.do_end, e.episode + 1, e.episode)),
                tr.step.eq(e.new_steps), tr.a.eq(e.s2[cb:]), tr.b.eq(e.s2[:cb]),
                tr.chosen.eq(e.c), tr.executed.eq(e.x), tr.stall.eq(e.stall),
                tr.w_valid.eq(e.write), tr.w_addr.eq(last.s), tr.w_entry.eq(last.c), tr.w_value.eq(e.new),
            ]
