"""InterleavedAccelerator: two agents over one pipelined datapath, a step every two cycles each (docs/spec.md 4.3)."""

from amaranth.hdl import Cat, Const, Module, Mux, Signal
from qaccel.prng import AGENT_SEED_XOR
from qaccel.tiles import Tile

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.env_sram import TILE_BITS, EnvSRAM
from gateware.blocks.action_sram import ActionSRAM
from gateware.blocks.policy import EPSILON_BITS, EpsilonGreedy
from gateware.blocks.prng import xorshift32_expr
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.select import onehot, select, select_onehot
from gateware.blocks.slip import Slip, drive_slipped_action
from gateware.tops.thesis import QAccelerator, drive_write_ports_and_status

#: The phases of an agent: WAIT0 (agent 1's first pass, stage B only), WAIT (its first draw decoded),
#: PRIME (the first step's draw decoded into its move), FRESH (the first step), RUN, DONE.
WAIT0, WAIT, PRIME, FRESH, RUN, DONE = range(6)


class _Agent:
    """The registers of one agent's state, as one copy of the two-deep ring (see the class below)."""

    def __init__(self, name, mm, abits, episode_bits, step_bits):
        def sig(width, field):
            return Signal(width, name=f"{name}_{field}")
        self.phase = sig(3, "phase")
        self.agent = sig(1, "id")
        self.a, self.b = sig(mm.row_bits, "a"), sig(mm.col_bits, "b")
        self.at_limit, self.last_episode = sig(1, "at_limit"), sig(1, "last_episode")
        self.steps = sig(step_bits, "steps")        # the previous step's number - 1
        self.episode = sig(episode_bits, "episode")
        self.prng = sig(32, "prng")
        # the draw in prng, decoded (a pass after it was drawn): explore flag, slip draw k, random action
        self.d_explore, self.d_k, self.d_rand = sig(1, "d_explore"), sig(2, "d_k"), sig(abits, "d_rand")
        self.explore, self.k_eff = sig(1, "explore"), sig(2, "k_eff")    # the move's draw, decoded
        self.slipped_rand, self.start_next = sig(abits, "slipped_rand"), sig(mm.addr_bits, "start_next")

    def fields(self):
        return [self.phase, self.agent, self.a, self.b, self.at_limit, self.last_episode, self.steps,
                self.episode, self.prng, self.d_explore, self.d_k, self.d_rand, self.explore, self.k_eff,
                self.slipped_rand, self.start_next]


class InterleavedAccelerator(QAccelerator):
    """Two agents (docs/spec.md section 4.3) on the datapath of
    :class:`~gateware.tops.pipelined.PipelinedAccelerator`, with a register rank cutting the step
    in two, so that each stage is half of one agent's step and the agents alternate.

    Parameters as :class:`~gateware.tops.thesis.QAccelerator` (``trace`` must be False, ``blocks`` is not
    supported); the record stream's payload has an ``agent`` field (1 bit, most significant).

    Every cycle, one agent is in **stage A** and the other in **stage B**, each agent's state in
    one copy of a two-deep ring of registers (:class:`_Agent`): at each clock edge the agent in
    stage A moves on to stage B with the results of stage A, and the agent leaving stage B, its
    step done, comes back to stage A -- where the SRAM words at its new position, read at that
    edge, are waiting.

    * stage A (SRAM outputs, the agent's previous step): tile -> ``ends``; the policy action,
      slipped and possibly replaced by the random action -> the executed action; every action's
      target from the position; the decoded next draw -- into the pipeline registers;
    * stage B: the executed action selects its target (or, when ``ends``, the registered move
      from the start) -> both SRAMs' read address; the record; the state updates.

    Timing: see docs/spec.md section 4.3 (cycles = max(2 N0 + 9, 2 N1 + 10) with an always-ready
    consumer). A record that cannot be stored holds both agents.
    """

    AGENT_BITS = 1
    agents = 2

    def __init__(self, rows, cols, n_actions, value_bits, *, trace=False, blocks=None, **kwargs):
        if trace or blocks is not None:
            raise ValueError("InterleavedAccelerator: no trace port and no blocks hook")
        super().__init__(rows, cols, n_actions, value_bits, trace=False, **kwargs)

    def elaborate(self, platform):
        m = Module()
        mm = self.memmap
        abits = self.actions.bits
        n = self.n_actions
        m.submodules.env_sram = env = EnvSRAM(self.rows, self.cols, self.env_init, sync_read=True)
        m.submodules.action_sram = act = ActionSRAM(self.rows, self.cols, n, self.value_bits, self.policy_init,
                                                    sync_read=True)
        m.submodules.policy = pol = EpsilonGreedy(n)     # for its explore output on a draw
        m.submodules.slip = slip = Slip(n)                # for its k output on a draw
        coords = [CoordUnit(self.rows, self.cols, n) for _ in range(n)]
        start_coords = [CoordUnit(self.rows, self.cols, n) for _ in range(n)]
        for code in range(n):
            m.submodules[f"coord_{code}"] = coords[code]
            m.submodules[f"coord_start_{code}"] = start_coords[code]

        # --- shared registers ----------------------------------------------------------------------
        running, started, wr_ignored = Signal(), Signal(), Signal()
        load, seed1_zero = Signal(), Signal()             # see the start below
        cfg_seed = Signal(32)
        cfg_episodes = Signal(self.episode_bits)
        cfg_max_steps = Signal(self.step_bits)
        cfg_start_a, cfg_start_b = Signal(mm.row_bits), Signal(mm.col_bits)
        cfg_epsilon = Signal(EPSILON_BITS)
        cfg_slippery = Signal()
        cfg_inputs = {"episodes": cfg_episodes, "max_steps": cfg_max_steps, "start_a": cfg_start_a,
                      "start_b": cfg_start_b, "epsilon": cfg_epsilon, "slippery": cfg_slippery}
        start_action = Signal(abits)
        start_targets = [Signal(mm.addr_bits, name=f"start_target_{c}") for c in range(n)]
        sa = _Agent("sa", mm, abits, self.episode_bits, self.step_bits)   # the agent in stage A
        sb = _Agent("sb", mm, abits, self.episode_bits, self.step_bits)   # the agent in stage B
        # stage A -> stage B pipeline registers (the agent in stage B's)
        p_ends, p_goal = Signal(), Signal()
        p_tile = Signal(TILE_BITS)
        p_exec = Signal(abits)                            # executed action of a move from the position
        p_targets = [Signal(mm.addr_bits, name=f"p_target_{c}") for c in range(n)]   # each action's
        # the next draw, decoded: explore, the slip draw (0 when not slippery) and the random action
        # slipped by it
        p_explore, p_k, p_rand = Signal(), Signal(2), Signal(abits)
        # the next step's move from the start as a one-hot choice of its target (none in the passes
        # WAIT0 and WAIT, whose start_next is kept: p_keep)
        p_start_oh, p_keep = Signal(n), Signal()
        p_restart = Signal()             # the move is from the start: p_ends, or a pass PRIME, WAIT, WAIT0
        p_limit, p_last = Signal(), Signal()              # the counters' flags if the episode goes on
        # xorshift32 of sb.prng, registered beside it at the A -> B edge (not at load: the agent
        # set up in stage B is in WAIT0, whose pass keeps its PRNG)
        sb_advanced = Signal(32)
        p_d_explore, p_d_k, p_d_rand = Signal(), Signal(2), Signal(abits)   # the stored draw, decoded

        results = self.results
        busy = Signal()
        m.d.comb += busy.eq(running | load | results.valid)
        accept = Signal()
        m.d.comb += accept.eq(self.start & ~busy)

        # --- stage A: the words at the agent's position --------------------------------------------
        tile = env.rd.data
        ends_a = (sa.phase == RUN) & ((tile == int(Tile.O)) | (tile == int(Tile.E)) | sa.at_limit)
        slipped_pol = Signal(abits)
        drive_slipped_action(m, self.actions, act.action, sa.k_eff, 1, slipped_pol)
        exec_a = Signal(abits)                            # the executed action of a move from the position
        m.d.comb += exec_a.eq(Mux(sa.explore, sa.slipped_rand, slipped_pol))
        for code, cu in enumerate(coords):
            m.d.comb += [cu.a.eq(sa.a), cu.b.eq(sa.b), cu.action.eq(code)]
        k_next = sa.d_k                  # the slip draw, 0 when not slippery (masked as it is decoded;
                                         # stale in the first passes, whose moves restart anyway)
        rand_next, start_slipped = Signal(abits), Signal(abits)
        keep_a = (sa.phase == WAIT) | (sa.phase == WAIT0)
        restart_a = ends_a | (sa.phase == PRIME) | keep_a
        drive_slipped_action(m, self.actions, sa.d_rand, k_next, 1, rand_next)
        drive_slipped_action(m, self.actions, start_action, k_next, 1, start_slipped)

        # --- stage B: the move, the record, the updates --------------------------------------------
        stall = Signal()
        m.d.comb += stall.eq(p_ends & results.valid & ~results.ready)
        from_pos = select(p_exec, p_targets)
        nxt = Signal(mm.addr_bits)
        m.d.comb += nxt.eq(Mux(p_restart, sb.start_next, from_pos))
        for sram in (env, act):
            m.d.comb += [sram.rd.addr.eq(nxt), sram.rd.en.eq(running & ~stall)]
        # the next step's move from the start, from its decoded draw
        start_next = select_onehot(p_start_oh, start_targets) | Mux(p_keep, sb.start_next, 0)
        for code, cu in enumerate(start_coords):
            m.d.comb += [cu.a.eq(cfg_start_a), cu.b.eq(cfg_start_b), cu.action.eq(code)]
        # Each action's target from the start, from the latched start only: registered in every
        # cycle (valid from the second cycle after ``load``, which copies the start in, and used from
        # the PRIME passes on, cycles 4 and 5 of a run).
        for target, cu in zip(start_targets, start_coords):
            m.d.sync += target.eq(Cat(Mux(cu.bump, cfg_start_b, cu.tb), Mux(cu.bump, cfg_start_a, cu.ta)))

        def init(agent, seed):
            return [agent.phase.eq(WAIT if agent is sa else WAIT0), agent.agent.eq(0 if agent is sa else 1),
                    agent.a.eq(shadow["start_a"]), agent.b.eq(shadow["start_b"]), agent.at_limit.eq(0),
                    agent.last_episode.eq(shadow["episodes"] == 1), agent.steps.eq(0), agent.episode.eq(0),
                    agent.prng.eq(xorshift32_expr(seed)), agent.explore.eq(0), agent.k_eff.eq(0),
                    agent.slipped_rand.eq(0), agent.start_next.eq(Cat(shadow["start_b"], shadow["start_a"]))]

        # The start edge samples the configuration; the cycle after it (``load``) sets both agents up
        # from that sample, so that no input reaches the agents' registers in the cycle of a start.
        # An agent's PRNG register holds the draw after its last one: it starts at xorshift32 of its
        # seed (agent 1: seed ^ AGENT_SEED_XOR, or AGENT_SEED_XOR if that is 0, compared at the
        # start) and advances at the end of each pass from WAIT on; stage A decodes it (the draw the
        # pass takes), into d_* for the next pass, straight from the register.
        # The inputs are sampled into ``shadow`` at every edge (no enable), so in the ``load``
        # cycle it holds their values of the start edge; ``load`` copies it into the configuration
        # registers, whose enable is thus a register (not the start input's path through busy).
        shadow = {name: Signal.like(sig, name=f"shadow_{name}") for name, sig in cfg_inputs.items()}
        m.d.sync += [shadow[name].eq(getattr(self, name)) for name in cfg_inputs]
        m.d.sync += [cfg_seed.eq(self.seed), seed1_zero.eq(self.seed == AGENT_SEED_XOR)]
        with m.If(load):
            m.d.sync += [sig.eq(shadow[name]) for name, sig in cfg_inputs.items()]
        # load and started as expressions without an enable (accept and load never coincide: busy)
        m.d.sync += [load.eq(accept), started.eq(started | accept)]
        upcoming = sa.prng               # the draw the agent in stage A takes in this pass
        m.d.comb += [
                     pol.r.eq(upcoming), pol.epsilon.eq(cfg_epsilon), pol.policy_action.eq(0),
                     slip.r.eq(upcoming), slip.enable.eq(1), slip.action_in.eq(0)]
        with m.If(load):
            m.d.sync += [running.eq(1), p_ends.eq(0), p_keep.eq(1), p_start_oh.eq(0), p_restart.eq(1)]   # sb: WAIT0
            m.d.sync += init(sa, cfg_seed) + init(sb, Mux(seed1_zero, AGENT_SEED_XOR, cfg_seed ^ AGENT_SEED_XOR))
        with m.Elif(running & ~stall):
            # stage A -> stage B: the agent and its stage-A results
            m.d.sync += [dst.eq(src) for dst, src in zip(sb.fields(), sa.fields())]
            m.d.sync += sb_advanced.eq(xorshift32_expr(sa.prng))     # the PRNG's next state, ahead
            m.d.sync += [p_ends.eq(ends_a), p_goal.eq(tile == int(Tile.E)), p_tile.eq(tile),
                         p_exec.eq(exec_a),
                         p_explore.eq(sa.d_explore), p_k.eq(k_next), p_rand.eq(rand_next),
                         p_keep.eq(keep_a), p_restart.eq(restart_a),
                         p_start_oh.eq(Mux(keep_a, 0, onehot(Mux(sa.d_explore, rand_next, start_slipped), n))),
                         p_d_explore.eq(pol.explore), p_d_k.eq(Mux(cfg_slippery, slip.k, 0)), p_d_rand.eq(upcoming[16:16 + abits]),
                         p_limit.eq((sa.steps + 2)[:self.step_bits] == cfg_max_steps),
                         p_last.eq((sa.episode + 2)[:self.episode_bits] == cfg_episodes)]
            for target, cu in zip(p_targets, coords):
                m.d.sync += target.eq(Cat(Mux(cu.bump, sa.b, cu.tb), Mux(cu.bump, sa.a, cu.ta)))
            # stage B -> stage A: the agent after its step. The position, step count, limit flag and
            # decoded draw are written whatever the phase (in WAIT, PRIME and DONE they are not used,
            # and a FRESH step restarts them), so that only the phase, the PRNG and (in WAIT, where it
            # must stay the start cell for the PRIME pass) start_next depend on it.
            restart_step = p_ends | (sb.phase == FRESH)
            m.d.sync += [sa.agent.eq(sb.agent), sa.a.eq(nxt[mm.col_bits:]), sa.b.eq(nxt[:mm.col_bits]),
                         sa.steps.eq(Mux(restart_step, 0, sb.steps + 1)),
                         sa.at_limit.eq(Mux(restart_step, cfg_max_steps == 1, p_limit)),
                         sa.explore.eq(p_explore), sa.k_eff.eq(p_k), sa.slipped_rand.eq(p_rand),
                         sa.start_next.eq(start_next),    # in WAIT still the start cell for the PRIME pass
                         sa.prng.eq(Mux(sb.phase == WAIT0, sb.prng, sb_advanced)),
                         sa.d_explore.eq(p_d_explore), sa.d_k.eq(p_d_k), sa.d_rand.eq(p_d_rand),
                         sa.episode.eq(Mux(p_ends, sb.episode + 1, sb.episode)),
                         sa.last_episode.eq(Mux(p_ends, p_last, sb.last_episode))]
            with m.Switch(sb.phase):
                with m.Case(WAIT0):
                    m.d.sync += sa.phase.eq(WAIT)
                with m.Case(WAIT):
                    m.d.sync += sa.phase.eq(PRIME)
                with m.Case(PRIME):
                    m.d.sync += sa.phase.eq(FRESH)
                with m.Case(FRESH):
                    m.d.sync += sa.phase.eq(RUN)
                with m.Case(RUN):
                    m.d.sync += sa.phase.eq(Mux(p_ends & sb.last_episode, DONE, RUN))
                with m.Default():
                    m.d.sync += sa.phase.eq(DONE)
            with m.If(p_ends & sb.last_episode & (sa.phase == DONE)):   # the other agent finished before
                m.d.sync += running.eq(0)

        # The start cell's word, read in the WAIT passes, is at the SRAM output in both PRIME passes
        # (cycles 4 and 5 of a run, cycle 0 the start edge's: no record can be waiting then, so no
        # stall); latched there,
        # its enable from the phase register alone.
        with m.If(running & (sa.phase == PRIME)):
            m.d.sync += start_action.eq(act.action)
        load_rec = running & ~stall & p_ends
        drive_record_register(m, results, load_rec, sb.episode, p_tile, sb.steps + 1, p_goal)
        with m.If(load_rec):
            m.d.sync += results.payload.agent.eq(sb.agent)
        drive_write_ports_and_status(m, self, env, act, busy, started, wr_ignored, accept)
        self.registers = {"running": running, "started": started, "wr_ignored": wr_ignored}
        self.instances = {"env_sram": env, "action_sram": act}
        return m
