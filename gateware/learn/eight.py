"""EightLearners: eight Q-learning or SARSA learners over one pipelined datapath, one exact
update per cycle (docs/spec.md section 9.7)."""

from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from qaccel import record
from qaccel.actions import action_set
from qaccel.learnconfig import FRACTION_BITS, RUN_BITS
from qaccel.memmap import MemMap

from qaccel.runconfig import DEFAULT_COUNTER_BITS
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS, Tile

from gateware.blocks.banks import Banks
from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.env_sram import EnvSRAM
from gateware.blocks.prng import xorshift32_expr
from gateware.blocks.record_register import drive_record_register
from gateware.learn.eight_queue import RunQueue, table_row_layout
from gateware.learn.row_argmax import RowArgmax
from gateware.learn.run_settings import RunSettings
from gateware.learn.tie_break import TieBreak
from gateware.blocks.slip import drive_slipped_action
from gateware.blocks.start_draw import is_free

#: Learners in the ring: one per pipeline stage (docs/spec.md section 9.7).
AGENTS = 8
AGENT_BITS = 3
#: The kinds of update a SARSA learner owes to its next pass (docs/spec.md section 9.7).
PENDING, ZERO, MAX = 0, 1, 2
#: The inputs latched at ``start`` (``cfg_<name>`` registers).
CONFIG = ("sarsa", "episodes", "max_steps", "start_a", "start_b", "seed", "slippery", "alpha", "gamma",
          "eps0", "eps_min", "decay", "r_step", "r_obstacle", "r_goal", "runs")
#: The inputs each option adds (docs/spec.md section 11), latched at ``start`` with the rest.
OPTION_INPUTS = {"wall_reward": "r_wall", "random_starts": "random_starts", "random_ties": "random_ties"}


class EightLearners(RunSettings, RunQueue, wiring.Component):
    """Eight independent Q-learners, each a docs/spec.md section 9 run with its own seed and
    Q bank, interleaved over one datapath cut into eight pipeline stages (a register ring):
    every cycle one learner enters stage 0 and one leaves stage 7, so each learner takes a
    step every eighth cycle and the eight together one step and one exact update per cycle.
    A learner's update is written in its pass's last cycle and its next pass reads the table
    in the cycle after, so no value is ever in flight for the learner that reads it: no
    forwarding and no stall (docs/spec.md section 9.7). Q-learning applies each step's update
    in its own pass. SARSA carries the update a step owes (``u_*`` in the learner's context:
    the pending update, or the episode's terminal or step-limit update) to the next pass, whose
    one update lane applies it; a pass without a step (a bubble) applies an end-of-episode
    update owed on the start row, and the last one after the last episode.

    The eight stages of one pass, each a clock cycle and a method ``_stage_0`` ... ``_stage_7``,
    are the table of docs/gateware.md ("Eight learners"). The epsilon decay of the learner's
    next episode is computed along the pass (a 16-bit multiply over stages 0 to 2).

    Parameters
    ----------
    rows, cols : int
        Grid size, 1..32 each; addresses ``(a << col_bits) | b``.
    n_actions : int
        4 or 8.
    q_bits : int
        W (2..32).
    episode_bits, step_bits : int
        Counter widths (default 8).
    env_init : list of int, optional
        Initial environment SRAM (tile codes in address order).
    q_init : list of list of int, optional
        Initial Q rows in address order, the same for every bank (default all zero).
    walls, wall_reward, random_starts, random_ties : bool
        The options of docs/spec.md section 11, off by default (the design without them): a 3-bit
        environment with walls (a move onto ``W`` is blocked); the inputs named below.
    run_settings : list of dict, optional
        Per-run settings (docs/spec.md 9.7, :mod:`gateware.learn.run_settings`; None: without them).

    Members
    -------
    sarsa : ``In(1)``
        0 Q-learning, 1 SARSA.
    episodes, max_steps, start_a, start_b, seed, slippery :
        As for :class:`~gateware.learn.learner.QLearner`; learner k is seeded
        :func:`qaccel.prng.agent_seed` (seed, k).
    alpha, gamma, eps0, eps_min, decay : ``In(16)``
        alpha_q, gamma_q, e0, e_min, decay_q.
    r_step, r_obstacle, r_goal : ``In(W)``
        R_T, R_O, R_E in two's complement.
    r_wall : ``In(W)``, only with ``wall_reward``
        R_W, the reward of a blocked move (off the grid or onto a wall).
    random_starts : ``In(1)``, only with ``random_starts``
        1: each episode starts at a cell drawn from the run's PRNG (section 11.2), a draw per pass;
        ``start_a``/``start_b`` are then the fallback cell (the first free cell).
    random_ties : ``In(1)``, only with ``random_ties``
        1: a greedy choice among tied maxima is drawn (section 11.3, :class:`TieBreak`).
    start : ``In(1)``
        Pulse: starts a job (of ``runs`` runs); every configuration input is latched at that edge.
        Ignored while busy.
    busy, done, wr_ignored : ``Out(1)``
        As for :class:`~gateware.learn.learner.QLearner`.
    saturated : ``Out(AGENTS)``
        Bit k sticky: an update of learner k's current (at the end: last) run clamped. Cleared by
        ``start`` and when learner k takes a new run.
    env_wr : ``Out(memory.WritePort.Signature(addr_width, shape=2))``
        Host write port of the environment SRAM (dropped while busy); 3 bits wide with ``walls``.
    q_wr : ``Out(memory.WritePort.Signature(3 + addr_width, shape=ArrayLayout(signed(W), n)))``
        Host write of a whole Q row of bank ``addr >> addr_width`` (dropped while busy).
    q_rd : ``Out(memory.ReadPort.Signature(3 + addr_width, ...))``
        Host read-back of a Q row while idle: ``data`` is the row at the ``addr`` of the
        previous cycle (a block-RAM read; ``en`` is ignored).
    settings_wr : only with ``run_settings``: :class:`~gateware.learn.run_settings.RunSettings`.
    runs : ``In(RUN_BITS)``
        The runs of the job (values below 8 count as 8): run j is seeded agent_seed(seed, j);
        a learner whose run is over drains its bank and, while runs wait, takes the next one
        on a cleared bank (docs/spec.md section 9.7).
    results : ``Out(stream.Signature(record.layout(episode_bits, step_bits, RUN_BITS)))``
        One record per episode of every run, ``agent`` the run.
    tables : ``Out(stream.Signature(table_row_layout(addr_width, row)))``
        With more than 8 runs, every run's final table, a row per cell in cell order, loaded in the
        drain pass's stage 2 (with 8 runs nothing is drained: read the banks through ``q_rd``).

    After ``elaborate``, ``q_write`` is the Q banks' write port (``addr`` = learner * depth +
    cell address, one ``en`` bit per entry), a hook for tests that watch the update sequence,
    ``q_banks`` the banks (:class:`~gateware.blocks.banks.Banks`: ``rd_a``, ``rd_b`` and
    ``wr``, the ports of stages 0, 2 and 7), and
    ``registers`` the ring's stage registers and counters (for the formal harness). The rules the
    proofs are about are small methods (``_move_target``, ``_limit_reached``, ...) that a broken
    variant overrides (gateware/formal/eight_broken.py, docs/formal.md).

    Timing
    ------
    Cycle 0 has ``start`` = 1; learner k enters stage 0 in cycle k + 2. With a job of 8 runs
    and a consumer that is always ready, ``cycles = max_k (8 N_k + k) + 4`` to the first cycle
    with ``done`` for Q-learning, ``max_k (8 (N_k + B_k) + k) + 3`` for SARSA with B_k bubbles;
    with more runs, each run is followed by a drain of rows * cols passes and ``cycles =
    max_k (8 L_k + k) + 11``, L_k the index of learner k's last drain pass. With exploring starts
    every draw is a pass of its own (N_k then counts the draws too). While an output holds a record
    or a table row that is not taken, every register of the ring and both Q reads hold.
    """

    def __init__(self, rows, cols, n_actions, q_bits, *, episode_bits=DEFAULT_COUNTER_BITS,
                 step_bits=DEFAULT_COUNTER_BITS, env_init=None, q_init=None, walls=False, wall_reward=False,
                 random_starts=False, random_ties=False, run_settings=None):
        self.registers = {}
        self.with_walls, self.with_wall_reward = bool(walls), bool(wall_reward)
        self.with_random_starts, self.with_random_ties = bool(random_starts), bool(random_ties)
        self.tile_bits = WALL_TILE_BITS if self.with_walls else TILE_BITS
        options = [name for name in OPTION_INPUTS if getattr(self, f"with_{name}")]
        self.config_names = CONFIG + tuple(OPTION_INPUTS[name] for name in options)
        self.memmap = mm = MemMap(rows, cols)
        self.rows, self.cols = rows, cols
        self.actions = action_set(n_actions)
        self.n_actions, self.q_bits = n_actions, q_bits
        self.episode_bits, self.step_bits = episode_bits, step_bits
        self.agents = AGENTS
        self.env_init = env_init
        self.row_layout = data.ArrayLayout(signed(q_bits), n_actions)
        depth = mm.depth
        lo, hi = -(1 << (q_bits - 1)), (1 << (q_bits - 1)) - 1
        rows_init = [[0] * n_actions for _ in range(depth)]
        if q_init is not None:
            q_init = [[int(v) for v in row] for row in q_init]
            if len(q_init) > depth or any(len(r) != n_actions or not all(lo <= v <= hi for v in r)
                                          for r in q_init):
                raise ValueError(f"EightLearners: q_init must be at most {depth} rows of "
                                 f"{n_actions} signed {q_bits}-bit values")
            rows_init[:len(q_init)] = q_init
        self.q_init = rows_init * AGENTS
        ab, fb = mm.addr_bits, FRACTION_BITS
        qab = AGENT_BITS + ab
        settings_port = self._settings_port(run_settings)
        super().__init__({
            "sarsa": In(1), "episodes": In(episode_bits), "max_steps": In(step_bits),
            "start_a": In(mm.row_bits), "start_b": In(mm.col_bits), "seed": In(32), "slippery": In(1),
            "alpha": In(fb), "gamma": In(fb), "eps0": In(fb), "eps_min": In(fb), "decay": In(fb),
            "r_step": In(q_bits), "r_obstacle": In(q_bits), "r_goal": In(q_bits),
            "start": In(1), "busy": Out(1), "done": Out(1), "wr_ignored": Out(1),
            "saturated": Out(AGENTS),
            "env_wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.tile_bits)),
            "q_wr": Out(memory.WritePort.Signature(addr_width=qab, shape=self.row_layout)),
            "q_rd": Out(memory.ReadPort.Signature(addr_width=qab, shape=self.row_layout)),
            "runs": In(RUN_BITS),
            "results": Out(stream.Signature(record.layout(episode_bits, step_bits, RUN_BITS))),
            "tables": Out(stream.Signature(table_row_layout(ab, self.row_layout))),
            **{OPTION_INPUTS[name]: In(q_bits if name == "wall_reward" else 1) for name in options},
            **settings_port,
        })

    def elaborate(self, platform):
        m = Module()
        e = self._control(m)
        self._memories(m, e)
        self._context(e)
        self._stage_0(m, e)
        self._stage_1(m, e)
        self._stage_2(m, e)
        self._stage_3(m, e)
        self._stage_4(m, e)
        self._stage_5(m, e)
        self._stage_6(m, e)
        self._stage_7(m, e)
        self._queue_of_runs(m, e)
        self._settings_memory(m, e)
        self._ring_back(m, e)
        self._finish(m, e)
        return m

    # --- the rules a broken variant replaces (gateware/formal/eight_broken.py) -------------------

    def _ring_runs(self, held):
        """The ring's enable ``run``: 0 while an output holds what was not taken (``held``)."""
        return ~held

    def _move_target(self, cu, pos):
        """The target of a move from ``pos`` by the coordinate unit ``cu``: ``pos`` on a bump."""
        return Mux(cu.bump, pos, Cat(cu.tb, cu.ta))

    def _limit_reached(self, steps, max_steps):
        """The step limit: the step after ``steps`` steps is the ``max_steps``-th."""
        return (steps + 1) == max_steps

    def _epsilon_floor(self, e_prod, e_min):
        """The decayed threshold ``max(e_min, e_prod)``."""
        return Mux(e_prod < e_min, e_min, e_prod)

    def _bank(self, agent):
        """The Q bank the learner ``agent`` writes."""
        return agent

    def _run_after(self, next_run):
        """The run to start after run ``next_run``."""
        return next_run + 1

    def _slot_agent(self, fill):
        """The learner given the ``fill``-th ring slot while the ring fills."""
        return fill

    # --- sub-blocks of elaborate, in the order of their statements ---------------------------------

    def _control(self, m):
        """The elaboration's signals (a namespace ``e``): busy, the latched configuration, ``run``."""
        e = SimpleNamespace(mm=self.memmap, acts=self.actions, w=self.q_bits, fb=FRACTION_BITS)
        busy, started, wr_ignored = Signal(), Signal(), Signal()
        cfg = {name: Signal.like(getattr(self, name), name=f"cfg_{name}") for name in self.config_names}
        accept = self.start & ~busy
        with m.If(accept):
            m.d.sync += [cfg[name].eq(getattr(self, name)) for name in self.config_names]
        last_episode = Signal(self.episode_bits)        # episodes - 1, latched with the rest
        with m.If(accept):
            m.d.sync += last_episode.eq(self.episodes - 1)
        # The whole ring waits while the output holds a record that is not taken.
        run = Signal()
        held = (self.results.valid & ~self.results.ready) | (self.tables.valid & ~self.tables.ready)
        m.d.comb += run.eq(self._ring_runs(held))
        e.busy, e.started, e.wr_ignored, e.cfg, e.accept = busy, started, wr_ignored, cfg, accept
        e.last_episode, e.run, e.sarsa = last_episode, run, cfg["sarsa"]
        return e

    def _memories(self, m, e):
        """The environment (shared) and the eight Q banks (:class:`~gateware.blocks.banks.Banks`), both
        read synchronously; the host ports. With walls a copy of the environment (``env_here``, written
        alike) reads the tile under the agent."""
        busy, run = e.busy, e.run
        m.submodules.env = env = EnvSRAM(self.rows, self.cols, self.env_init, True, tile_bits=self.tile_bits)
        e.env_here = None
        if self.with_walls:
            m.submodules.env_here = e.env_here = here = EnvSRAM(self.rows, self.cols, self.env_init, True,
                                                                tile_bits=self.tile_bits)
            m.d.comb += [here.wr.addr.eq(self.env_wr.addr), here.wr.data.eq(self.env_wr.data),
                         here.wr.en.eq(self.env_wr.en & ~busy), here.rd.en.eq(run)]
        # the banks: a memory per learner, whose ports the two reads and the write of a cycle never share
        m.submodules.qbanks = banks = Banks(e.mm.addr_bits, self.row_layout, self.q_init, AGENTS)
        rd_a, rd_b, wr = banks.rd_a, banks.rd_b, banks.wr
        self.q_banks = banks   # verification hooks of the last elaborate: the banks, and their write port
        self.q_write = wr      # (addr = learner * depth + cell, as one table's; tests watch it)
        m.d.comb += [env.wr.addr.eq(self.env_wr.addr), env.wr.data.eq(self.env_wr.data),
                     env.wr.en.eq(self.env_wr.en & ~busy),
                     rd_a.en.eq(run | ~busy), rd_b.en.eq(run), env.rd.en.eq(run)]
        with m.If(busy & (self.env_wr.en | self.q_wr.en)):
            m.d.sync += e.wr_ignored.eq(1)
        e.env, e.rd_a, e.rd_b, e.wr = env, rd_a, rd_b, wr

    def _context(self, e):
        """The context a learner carries around the ring, and P0.

        ``u_*`` is the update a SARSA learner owes (docs/spec.md section 9.7): its kind, entry,
        reward, old value and the row of its maximum. ``job`` is the run the learner works on;
        ``drain`` marks its drain passes (the cell is (a, b)), ``refill`` that a waiting run
        follows them (docs/spec.md section 9.7)."""
        mm, w = e.mm, e.w
        e.ctx_shape = dict(live=1, agent=AGENT_BITS, job=RUN_BITS, drain=1, refill=1, a=mm.row_bits,
                           b=mm.col_bits, steps=self.step_bits, ep=self.episode_bits, x=32, e=e.fb,
                           u_valid=1, u_kind=2, u_s=mm.addr_bits, u_c=e.acts.bits, u_rho=w, u_q=signed(w),
                           u_s2=mm.addr_bits, owing=1)
        if self.with_random_starts:    # a draw pass, and the draws of this episode's start before it
            e.ctx_shape.update(drawing=1, draws=4)
        e.ctx_shape.update(self._settings_context(e))    # the run's own settings, if per run
        e.p = [None] * 8
        e.p[0] = self._regs(0, **e.ctx_shape)
        e.ctx_fields = tuple(e.ctx_shape)

    @staticmethod
    def _regs(stage, /, **shapes):
        """The pipeline registers in front of ``stage``, loaded while the ring runs."""
        return {name: Signal(shape, name=f"p{stage}_{name}") for name, shape in shapes.items()}

    @staticmethod
    def _load(m, e, regs_, /, **values):
        """Load ``values`` into the registers ``regs_`` while the ring runs."""
        with m.If(e.run):
            m.d.sync += [regs_[k].eq(v) for k, v in values.items()]

    def _carry(self, m, e, stage, /, **extra):
        """Registers of stage ``stage``: the context of ``stage - 1`` plus ``extra``."""
        r = self._regs(stage, **e.ctx_shape, **extra)
        self._load(m, e, r, **{k: e.p[stage - 1][k] for k in e.ctx_fields})
        return r

    def _stage_0(self, m, e):
        """Stage 0: the draw, the move targets, the limit tests, the Q row read at the position."""
        c0, cfg, ab = e.p[0], e.cfg, e.mm.addr_bits
        pos0 = Cat(c0["b"], c0["a"])
        targets = []
        for code in range(e.acts.n):
            m.submodules[f"coord_{code}"] = cu = CoordUnit(self.rows, self.cols, e.acts.n)
            t = Signal(ab, name=f"s0_target_{code}")
            m.d.comb += [cu.a.eq(c0["a"]), cu.b.eq(c0["b"]), cu.action.eq(code), t.eq(self._move_target(cu, pos0))]
            targets.append(t)
        e.tnames = tnames = {f"t{k}": ab for k in range(e.acts.n)}
        # A bubble: an end-of-episode update owed on the start row, or after the last episode.
        bub = Signal(name="s0_bubble")
        owed = c0["u_valid"] & (c0["u_kind"] != PENDING) & ((c0["u_s"] == pos0) | c0["owing"])
        m.d.comb += bub.eq(owed & ~c0["drawing"] if self.with_random_starts else owed)   # a draw pass applies it
        m.d.comb += e.rd_a.addr.eq(Mux(e.busy, Cat(pos0, c0["agent"]), self.q_rd.addr))
        m.d.comb += self.q_rd.data.eq(e.rd_a.data)
        e.p[1] = self._carry(m, e, 1, bub=1, cut=1, last=1, e_lo=24, e_hi=24, **tnames)
        self._load(m, e, e.p[1], x=Mux(bub, c0["x"], xorshift32_expr(c0["x"])), bub=bub,
                   cut=self._limit_reached(c0["steps"], cfg["max_steps"]),
                   last=c0["ep"] == self._setting(e, c0, "last"), e_lo=c0["e"] * self._setting(e, c0, "decay")[:8],
                   e_hi=c0["e"] * self._setting(e, c0, "decay")[8:], **{f"t{k}": targets[k] for k in range(e.acts.n)})

    def _stage_1(self, m, e):
        """Stage 1: the argmax of the row, the draw decoded, the chosen action."""
        c1, abits, fb = e.p[1], e.acts.bits, e.fb
        m.submodules.argmax_a = am_a = RowArgmax(e.acts.n, e.w)
        m.d.comb += am_a.row.eq(e.rd_a.data)
        explore = c1["x"][:16] < c1["e"]
        greedy = am_a.argmax
        if self.with_random_ties:
            m.submodules.tie_break = tb = TieBreak(e.acts.n, e.w)
            m.d.comb += [tb.row.eq(e.rd_a.data), tb.r.eq(c1["x"])]
            greedy = Mux(e.cfg["random_ties"], tb.choice, am_a.argmax)
        walls = dict(own_max=signed(e.w)) if self.with_walls else {}     # m of a move onto a wall (Q-learning)
        e.p[2] = self._carry(m, e, 2, bub=1, cut=1, last=1, row=self.row_layout, chosen=abits, k=2, e_prod=fb,
                             **e.tnames, **walls)
        self._load(m, e, e.p[2], bub=c1["bub"], cut=c1["cut"], last=c1["last"], row=e.rd_a.data,
                   chosen=Mux(explore, c1["x"][16:16 + abits], greedy), k=(c1["x"][19:32] * 3) >> 13,
                   e_prod=(c1["e_lo"] + (c1["e_hi"] << 8)) >> fb, **{k: c1[k] for k in e.tnames},
                   **({"own_max": am_a.max} if self.with_walls else {}))
        if self.with_random_starts:
            self._draw_cell(m, e, c1)

    def _stage_2(self, m, e):
        """Stage 2: slip, the target, the entries; the environment and Q row reads; a drained row."""
        c2, cfg, sarsa, acts, ab, w = e.p[2], e.cfg, e.sarsa, e.acts, e.mm.addr_bits, e.w
        abits = acts.bits
        executed = Signal(abits, name="s2_executed")
        drive_slipped_action(m, acts, c2["chosen"], c2["k"], cfg["slippery"], executed)
        target = c2["t0"]
        for code in range(1, acts.n):
            target = Mux(executed == code, c2[f"t{code}"], target)
        target_s = Signal(ab, name="s2_target")
        pos2 = Cat(c2["b"], c2["a"])
        # A draw pass reads the tile of its drawn cell (the position, from stage 1).
        env_addr = Mux(c2["drawing"], pos2, target_s) if self.with_random_starts else target_s
        m.d.comb += [target_s.eq(target), e.env.rd.addr.eq(env_addr),
                     e.rd_b.addr.eq(Cat(Mux(sarsa & (c2["u_kind"] == MAX), c2["u_s2"], target_s), c2["agent"]))]
        if self.with_walls:
            m.d.comb += e.env_here.rd.addr.eq(pos2)
        q_step = c2["row"][c2["chosen"]]
        e.sat_bits = Signal(AGENTS, name="saturated_bits")
        self._tables_output(m, e, c2, pos2)
        e.keep = keep = dict(bub=1, cut=1, last=1, chosen=abits, target=ab, q_step=signed(w), q_old=signed(w),
                             e_dec=e.fb, same=1, pend=1, w_addr=ab, w_c=abits, w_en=1)
        walls = dict(own_max=signed(w)) if self.with_walls else {}
        e.p[3] = self._carry(m, e, 3, **keep, **walls)
        no_step = c2["bub"] | c2["drawing"] if self.with_random_starts else c2["bub"]    # Q-learning writes on a step
        self._load(m, e, e.p[3], **{k: c2[k] for k in walls}, bub=c2["bub"], cut=c2["cut"], last=c2["last"],
                   chosen=c2["chosen"],
                   target=target_s, q_step=q_step, q_old=Mux(c2["drain"], 0, Mux(sarsa, c2["u_q"], q_step)),
                   e_dec=self._epsilon_floor(c2["e_prod"], self._setting(e, c2, "eps_min")),
                   same=c2["u_valid"] & (c2["u_s"] == pos2) & (c2["u_c"] == c2["chosen"]),
                   pend=sarsa & (c2["u_kind"] == PENDING),
                   w_addr=Mux(sarsa & ~c2["drain"], c2["u_s"], pos2), w_c=Mux(sarsa, c2["u_c"], c2["chosen"]),
                   w_en=Mux(c2["drain"], c2["refill"], Mux(sarsa, c2["u_valid"], ~no_step)))

    def _stage_3(self, m, e):
        """Stage 3: the tile, the reward, the bootstrap value before its last choice. With walls a
        move onto ``W`` lands where it stands (its tile from ``env_here``, m its own row's maximum);
        a blocked move's reward is R_W with ``wall_reward``; a draw pass tests its cell."""
        c3, cfg, sarsa, keep, w = e.p[3], e.cfg, e.sarsa, e.keep, e.w
        tile = raw = e.env.rd.data
        m.submodules.argmax_b = am_b = RowArgmax(e.acts.n, w)
        m.d.comb += am_b.row.eq(e.rd_b.data)
        pos3 = Cat(c3["b"], c3["a"])
        landing, m_max, blocked = c3["target"], am_b.max, c3["target"] == pos3     # off the grid: stays
        if self.with_walls:
            onto_wall = raw == Tile.W
            tile, landing = Mux(onto_wall, e.env_here.rd.data, raw), Mux(onto_wall, pos3, c3["target"])
            m_max, blocked = Mux(onto_wall & ~sarsa, c3["own_max"], am_b.max), blocked | onto_wall
        rho = Mux(tile == Tile.E, cfg["r_goal"], Mux(tile == Tile.O, cfg["r_obstacle"], cfg["r_step"]))
        if self.with_wall_reward:
            rho = Mux(blocked, cfg["r_wall"], rho)
        terminal = (tile == Tile.O) | (tile == Tile.E)
        keep.update(tile=TILE_BITS, terminal=1, rho=w, **({"free": 1} if self.with_random_starts else {}))
        e.p[4] = self._carry(m, e, 4, **keep, rho_lane=w, zero=1, m_sel=signed(w))
        self._load(m, e, e.p[4], **{k: c3[k] for k in keep if k in c3}, tile=tile, terminal=terminal, rho=rho,
                   rho_lane=Mux(c3["drain"], 0, Mux(sarsa, c3["u_rho"], rho)),
                   zero=Mux(sarsa, c3["u_kind"] == ZERO, terminal) | c3["drain"],
                   m_sel=Mux(c3["pend"], c3["q_step"], m_max))
        if self.with_walls:
            self._load(m, e, e.p[4], target=landing)
        if self.with_random_starts:
            self._load(m, e, e.p[4], free=is_free(raw))

    def _stage_4(self, m, e):
        """Stage 4: m, gamma_q * m as two partial products, rho - q_old."""
        c4, w = e.p[4], e.w
        m_val = Mux(c4["zero"], 0, c4["m_sel"])
        g_lo, g_hi = Signal(signed(9), name="s4_g_lo"), Signal(signed(9), name="s4_g_hi")
        m.d.comb += [g_lo.eq(self._setting(e, c4, "gamma")[:8]), g_hi.eq(self._setting(e, c4, "gamma")[8:])]
        e.p[5] = self._carry(m, e, 5, **e.keep, rq=signed(w + 1), gm_lo=signed(w + 9), gm_hi=signed(w + 9))
        self._load(m, e, e.p[5], **{k: c4[k] for k in e.keep}, rq=c4["rho_lane"].as_signed() - c4["q_old"],
                   gm_lo=g_lo * m_val, gm_hi=g_hi * m_val)

    def _stage_5(self, m, e):
        """Stage 5: t - q_old = ((rho - q_old) << 16 + gamma_q * m) >> 16."""
        c5, fb = e.p[5], e.fb
        e.p[6] = self._carry(m, e, 6, **e.keep, diff=signed(e.w + 2))
        self._load(m, e, e.p[6], **{k: c5[k] for k in e.keep},
                   diff=((c5["rq"] << fb) + c5["gm_lo"] + (c5["gm_hi"] << 8)) >> fb)

    def _stage_6(self, m, e):
        """Stage 6: alpha_q * (t - q_old) as two partial products."""
        c6, w = e.p[6], e.w
        a_lo, a_hi = Signal(signed(9), name="s6_a_lo"), Signal(signed(9), name="s6_a_hi")
        m.d.comb += [a_lo.eq(self._setting(e, c6, "alpha")[:8]), a_hi.eq(self._setting(e, c6, "alpha")[8:])]
        e.p[7] = self._carry(m, e, 7, **e.keep, pl=signed(w + 11), ph=signed(w + 11))
        self._load(m, e, e.p[7], **{k: c6[k] for k in e.keep}, pl=a_lo * c6["diff"], ph=a_hi * c6["diff"])

    def _stage_7(self, m, e):
        """Stage 7: the new value, its saturation, the write of the entry (or the host's), the record."""
        c7, w, fb, busy = e.p[7], e.w, e.fb, e.busy
        raw = Signal(signed(w + 3), name="s7_raw")
        m.d.comb += raw.eq(((c7["q_old"] << fb) + c7["pl"] + (c7["ph"] << 8)) >> fb)
        lo, hi = -(1 << (w - 1)), (1 << (w - 1)) - 1
        new = Signal(signed(w), name="s7_new")
        clamped = Signal(name="s7_clamped")
        m.d.comb += [clamped.eq((raw > hi) | (raw < lo)),
                     new.eq(Mux(raw > hi, hi, Mux(raw < lo, lo, raw)))]
        live, end, step = Signal(name="s7_live"), Signal(name="s7_end"), Signal(name="s7_step")
        steps = live & ~c7["bub"] & ~c7["drain"]
        m.d.comb += [live.eq(c7["live"] & busy), step.eq(steps & ~c7["drawing"] if self.with_random_starts else steps),
                     end.eq(step & (c7["terminal"] | c7["cut"]))]
        writes = live & c7["w_en"]
        wr = e.wr
        m.d.comb += wr.addr.eq(Mux(busy, Cat(c7["w_addr"], self._bank(c7["agent"])), self.q_wr.addr))
        for code in range(e.acts.n):
            m.d.comb += [wr.data[code].eq(Mux(busy, new, self.q_wr.data[code])),
                         wr.en[code].eq(Mux(busy, writes & e.run & ((c7["w_c"] == code) | c7["drain"]),
                                            self.q_wr.en))]
        e.new, e.clamped, e.live, e.end, e.step, e.writes = new, clamped, live, end, step, writes
        self._record_output(m, e, c7)

    def _record_output(self, m, e, c7):
        """The ``results`` stream: the record of an episode that ends in stage 7, ``agent`` its run."""
        drive_record_register(m, self.results, e.end & e.run, c7["ep"], c7["tile"], c7["steps"] + 1,
                              c7["tile"] == Tile.E)
        with m.If(e.end & e.run):
            m.d.sync += self.results.payload.agent.eq(c7["job"])

    def _next_step(self, e, last_end):
        """Statements that put a learner's context after its step in stage 7 into P0."""
        c_in, c7, cb, sarsa, end = e.p[0], e.p[7], e.mm.col_bits, e.sarsa, e.end
        return self._episode_draws(e, end & ~c7["last"], c7) + [
            c_in["a"].eq(Mux(end, self._setting(e, c7, "start_a"), c7["target"][cb:])),
            c_in["b"].eq(Mux(end, self._setting(e, c7, "start_b"), c7["target"][:cb])),
            c_in["steps"].eq(Mux(end, 0, c7["steps"] + 1)),
            c_in["ep"].eq(Mux(end, c7["ep"] + 1, c7["ep"])),
            c_in["e"].eq(Mux(end, c7["e_dec"], c7["e"])),
            c_in["u_valid"].eq(sarsa),
            c_in["u_kind"].eq(Mux(c7["terminal"], ZERO, Mux(c7["cut"], MAX, PENDING))),
            c_in["u_s"].eq(Cat(c7["b"], c7["a"])), c_in["u_c"].eq(c7["chosen"]), c_in["u_rho"].eq(c7["rho"]),
            c_in["u_q"].eq(Mux(c7["same"] & e.writes, e.new, c7["q_step"])), c_in["u_s2"].eq(c7["target"]),
            c_in["owing"].eq(sarsa & last_end),
        ]
