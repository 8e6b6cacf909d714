"""TwoAgentAccelerator: two agents over one pipelined datapath, a step every two cycles each (docs/spec.md 4.3)."""

from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal
from qaccel.prng import AGENT_SEED_XOR
from qaccel.tiles import Tile

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.env_sram import TILE_BITS, EnvSRAM
from gateware.blocks.action_sram import ActionSRAM
from gateware.blocks.epsilon_greedy import EPSILON_BITS, EpsilonGreedy
from gateware.blocks.prng import xorshift32_expr
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.select import onehot, select, select_onehot
from gateware.blocks.slip import Slip, drive_slipped_action
from gateware.tops.thesis import QAccelerator, drive_write_ports_and_status

#: The phases of an agent: WAIT0 (agent 1's first pass, stage B only), WAIT (its first draw decoded),
#: PRIME (the first step's draw decoded into its move), FRESH (the first step), RUN, DONE.
WAIT0, WAIT, PRIME, FRESH, RUN, DONE = range(6)


@dataclass(frozen=True)
class TwoAgentBlocks:
    """The classes (or any factories) :class:`TwoAgentAccelerator` builds its blocks with.

    The verification hook of :class:`gateware.tops.thesis.Blocks` for the two-agent top, whose
    counters, comparators and PRNG are its own registers and expressions, not blocks: the default
    is the real blocks; one field per kind of block instance, called with the real class's
    arguments: ``env_sram(rows, cols, env_init, sync_read=True)``, ``action_sram(rows, cols,
    n_actions, value_bits, policy_init, sync_read=True)``, ``policy(n_actions)``,
    ``slip(n_actions)`` and ``coord_unit(rows, cols, n_actions)`` (for each of ``coord_0`` ..
    ``coord_{n-1}`` and ``coord_start_0`` .., each given a constant action).
    """

    env_sram: Callable = EnvSRAM
    action_sram: Callable = ActionSRAM
    policy: Callable = EpsilonGreedy
    slip: Callable = Slip
    coord_unit: Callable = CoordUnit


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
        """The registers, in the order the ring copies them."""
        return [self.phase, self.agent, self.a, self.b, self.at_limit, self.last_episode, self.steps,
                self.episode, self.prng, self.d_explore, self.d_k, self.d_rand, self.explore, self.k_eff,
                self.slipped_rand, self.start_next]


class TwoAgentAccelerator(QAccelerator):
    """Two agents (docs/spec.md section 4.3) on the datapath of
    :class:`~gateware.tops.pipelined.PipelinedAccelerator`, with a register rank cutting the step
    in two, so that each stage is half of one agent's step and the agents alternate.

    Parameters as :class:`~gateware.tops.thesis.QAccelerator` (``trace`` must be False; ``blocks`` is an
    :class:`TwoAgentBlocks`); the record stream's payload has an ``agent`` field (1 bit, most
    significant). :attr:`instances` has every block by submodule name.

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
    BLOCKS = TwoAgentBlocks

    def __init__(self, rows, cols, n_actions, value_bits, *, trace=False, **kwargs):
        if trace:
            raise ValueError("TwoAgentAccelerator: no trace port")
        super().__init__(rows, cols, n_actions, value_bits, trace=False, **kwargs)

    def elaborate(self, platform):
        """The two-agent top (class docstring): blocks, registers, stage A, stage B, the ring, record, ports."""
        m = Module()
        blk = self._add_blocks(m)
        s = self._new_registers()
        s.busy, s.accept = self._drive_busy(m, s.running | s.load)
        self._drive_stage_a(m, blk, s)
        self._drive_stage_b(m, blk, s)
        self._drive_ring(m, blk, s)
        load_rec = s.running & ~s.stall & s.p_ends
        drive_record_register(m, self.results, load_rec, s.sb.episode, s.p_tile, s.sb.steps + 1, s.p_goal)
        with m.If(load_rec):
            m.d.sync += self.results.payload.agent.eq(s.sb.agent)
        drive_write_ports_and_status(m, self, blk.env_sram, blk.action_sram, s.busy, s.started, s.wr_ignored,
                                     s.accept)
        self.registers = {"running": s.running, "started": s.started, "wr_ignored": s.wr_ignored}
        self.instances = {name: inst for name, inst in vars(blk).items() if not isinstance(inst, list)}
        return m

    def _add_blocks(self, m):
        """The blocks as submodules of ``m``, by name; ``coords``/``start_coords``: CoordUnits by action."""
        blk, n = self.blocks, self.n_actions
        made = {"env_sram": blk.env_sram(self.rows, self.cols, self.env_init, sync_read=True),
                "action_sram": blk.action_sram(self.rows, self.cols, n, self.value_bits, self.policy_init,
                                               sync_read=True),
                "policy": blk.policy(n),        # for its explore output on a draw
                "slip": blk.slip(n)}            # for its k output on a draw
        for code in range(n):
            made[f"coord_{code}"] = blk.coord_unit(self.rows, self.cols, n)
            made[f"coord_start_{code}"] = blk.coord_unit(self.rows, self.cols, n)
        for name, inst in made.items():
            m.submodules[name] = inst
        return SimpleNamespace(**made, coords=[made[f"coord_{code}"] for code in range(n)],
                               start_coords=[made[f"coord_start_{code}"] for code in range(n)])

    def _new_registers(self):
        """The shared registers, the agents' ``sa`` (stage A) and ``sb`` (B), and the A -> B ``p_*``."""
        mm, abits, n = self.memmap, self.actions.bits, self.n_actions
        running, started, wr_ignored = Signal(), Signal(), Signal()
        load, seed1_zero = Signal(), Signal()             # see _drive_ring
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
        return SimpleNamespace(
            running=running, started=started, wr_ignored=wr_ignored, load=load, seed1_zero=seed1_zero,
            cfg_seed=cfg_seed, cfg_episodes=cfg_episodes, cfg_max_steps=cfg_max_steps, cfg_start_a=cfg_start_a,
            cfg_start_b=cfg_start_b, cfg_epsilon=cfg_epsilon, cfg_slippery=cfg_slippery, cfg_inputs=cfg_inputs,
            start_action=start_action, start_targets=start_targets, sa=sa, sb=sb,
            p_ends=p_ends, p_goal=p_goal, p_tile=p_tile, p_exec=p_exec, p_targets=p_targets,
            p_explore=p_explore, p_k=p_k, p_rand=p_rand, p_start_oh=p_start_oh, p_keep=p_keep,
            p_restart=p_restart, p_limit=p_limit, p_last=p_last, sb_advanced=sb_advanced,
            p_d_explore=p_d_explore, p_d_k=p_d_k, p_d_rand=p_d_rand)

    def _drive_stage_a(self, m, blk, s):
        """Stage A, from the words at the agent's position: its ``ends_a``, ``exec_a``, next draw, into ``s``."""
        sa, abits = s.sa, self.actions.bits
        s.tile = tile = blk.env_sram.rd.data
        s.ends_a = (sa.phase == RUN) & ((tile == int(Tile.O)) | (tile == int(Tile.E)) | sa.at_limit)
        slipped_pol = Signal(abits)
        drive_slipped_action(m, self.actions, blk.action_sram.action, sa.k_eff, 1, slipped_pol)
        exec_a = Signal(abits)                            # the executed action of a move from the position
        m.d.comb += exec_a.eq(Mux(sa.explore, sa.slipped_rand, slipped_pol))
        s.exec_a = exec_a
        for code, cu in enumerate(blk.coords):
            m.d.comb += [cu.a.eq(sa.a), cu.b.eq(sa.b), cu.action.eq(code)]
        s.k_next = k_next = sa.d_k       # the slip draw, 0 when not slippery (masked as it is decoded;
                                         # stale in the first passes, whose moves restart anyway)
        rand_next, start_slipped = Signal(abits), Signal(abits)
        s.rand_next, s.start_slipped = rand_next, start_slipped
        s.keep_a = (sa.phase == WAIT) | (sa.phase == WAIT0)
        s.restart_a = s.ends_a | (sa.phase == PRIME) | s.keep_a
        drive_slipped_action(m, self.actions, sa.d_rand, k_next, 1, rand_next)
        drive_slipped_action(m, self.actions, s.start_action, k_next, 1, start_slipped)

    def _drive_stage_b(self, m, blk, s):
        """Stage B, the move to the SRAMs' read address: sets ``s.stall nxt start_next``; the start targets."""
        results, sb = self.results, s.sb
        stall = Signal()
        m.d.comb += stall.eq(s.p_ends & results.valid & ~results.ready)
        s.stall = stall
        from_pos = select(s.p_exec, s.p_targets)
        nxt = Signal(self.memmap.addr_bits)
        m.d.comb += nxt.eq(Mux(s.p_restart, sb.start_next, from_pos))
        s.nxt = nxt
        for sram in (blk.env_sram, blk.action_sram):
            m.d.comb += [sram.rd.addr.eq(nxt), sram.rd.en.eq(s.running & ~stall)]
        # the next step's move from the start, from its decoded draw
        s.start_next = select_onehot(s.p_start_oh, s.start_targets) | Mux(s.p_keep, sb.start_next, 0)
        for code, cu in enumerate(blk.start_coords):
            m.d.comb += [cu.a.eq(s.cfg_start_a), cu.b.eq(s.cfg_start_b), cu.action.eq(code)]
        # Each action's target from the start, from the latched start only: registered in every
        # cycle (valid from the second cycle after ``load``, which copies the start in, and used from
        # the PRIME passes on, cycles 4 and 5 of a run).
        for target, cu in zip(s.start_targets, blk.start_coords):
            m.d.sync += target.eq(Cat(Mux(cu.bump, s.cfg_start_b, cu.tb), Mux(cu.bump, s.cfg_start_a, cu.ta)))

    def _drive_ring(self, m, blk, s):
        """The configuration latch, both agents set up at ``load``, then a turn of the ring per cycle."""
        # The start edge samples the configuration; the cycle after it (``load``) sets both agents up
        # from that sample, so that no input reaches the agents' registers in the cycle of a start.
        # An agent's PRNG register holds the draw after its last one: it starts at xorshift32 of its
        # seed (agent 1: seed ^ AGENT_SEED_XOR, or AGENT_SEED_XOR if that is 0, compared at the
        # start) and advances at the end of each pass from WAIT on; stage A decodes it (the draw the
        # pass takes), into d_* for the next pass, straight from the register.
        # The inputs are sampled into ``shadow`` at every edge (no enable), so in the ``load``
        # cycle it holds their values of the start edge; ``load`` copies it into the configuration
        # registers, whose enable is thus a register (not the start input's path through busy).
        load, pol, slip = s.load, blk.policy, blk.slip
        shadow = {name: Signal.like(sig, name=f"shadow_{name}") for name, sig in s.cfg_inputs.items()}
        m.d.sync += [shadow[name].eq(getattr(self, name)) for name in s.cfg_inputs]
        m.d.sync += [s.cfg_seed.eq(self.seed), s.seed1_zero.eq(self.seed == AGENT_SEED_XOR)]
        with m.If(load):
            m.d.sync += [sig.eq(shadow[name]) for name, sig in s.cfg_inputs.items()]
        # load and started as expressions without an enable (accept and load never coincide: busy)
        m.d.sync += [load.eq(s.accept), s.started.eq(s.started | s.accept)]
        s.upcoming = upcoming = s.sa.prng    # the draw the agent in stage A takes in this pass
        m.d.comb += [
                     pol.r.eq(upcoming), pol.epsilon.eq(s.cfg_epsilon), pol.policy_action.eq(0),
                     slip.r.eq(upcoming), slip.enable.eq(1), slip.action_in.eq(0)]
        with m.If(load):
            m.d.sync += [s.running.eq(1), s.p_ends.eq(0), s.p_keep.eq(1), s.p_start_oh.eq(0),
                         s.p_restart.eq(1)]   # sb: WAIT0
            m.d.sync += (self._agent_init(s.sa, 0, shadow, s.cfg_seed)
                         + self._agent_init(s.sb, 1, shadow, Mux(s.seed1_zero, AGENT_SEED_XOR,
                                                              s.cfg_seed ^ AGENT_SEED_XOR)))
        with m.Elif(s.running & ~s.stall):
            self._drive_a_to_b(m, blk, s)
            self._drive_b_to_a(m, s)
        # The start cell's word, read in the WAIT passes, is at the SRAM output in both PRIME passes
        # (cycles 4 and 5 of a run, cycle 0 the start edge's: no record can be waiting then, so no
        # stall); latched there,
        # its enable from the phase register alone.
        with m.If(s.running & (s.sa.phase == PRIME)):
            m.d.sync += s.start_action.eq(blk.action_sram.action)

    def _agent_init(self, agent, ident, shadow, seed):
        """Assignments setting ``agent`` up as agent ``ident`` (0: WAIT, 1: WAIT0) from ``shadow``, ``seed``."""
        return [agent.phase.eq(WAIT if ident == 0 else WAIT0), agent.agent.eq(ident),
                agent.a.eq(shadow["start_a"]), agent.b.eq(shadow["start_b"]), agent.at_limit.eq(0),
                agent.last_episode.eq(shadow["episodes"] == 1), agent.steps.eq(0), agent.episode.eq(0),
                agent.prng.eq(xorshift32_expr(seed)), agent.explore.eq(0), agent.k_eff.eq(0),
                agent.slipped_rand.eq(0), agent.start_next.eq(Cat(shadow["start_b"], shadow["start_a"]))]

    def _drive_a_to_b(self, m, blk, s):
        """The turn, stage A -> stage B: the agent and its stage-A results into ``sb`` and ``p_*``."""
        sa, sb, n, abits = s.sa, s.sb, self.n_actions, self.actions.bits
        m.d.sync += [dst.eq(src) for dst, src in zip(sb.fields(), sa.fields())]
        m.d.sync += s.sb_advanced.eq(xorshift32_expr(sa.prng))     # the PRNG's next state, ahead
        m.d.sync += [s.p_ends.eq(s.ends_a), s.p_goal.eq(s.tile == int(Tile.E)), s.p_tile.eq(s.tile),
                     s.p_exec.eq(s.exec_a),
                     s.p_explore.eq(sa.d_explore), s.p_k.eq(s.k_next), s.p_rand.eq(s.rand_next),
                     s.p_keep.eq(s.keep_a), s.p_restart.eq(s.restart_a),
                     s.p_start_oh.eq(Mux(s.keep_a, 0, onehot(Mux(sa.d_explore, s.rand_next, s.start_slipped), n))),
                     s.p_d_explore.eq(blk.policy.explore), s.p_d_k.eq(Mux(s.cfg_slippery, blk.slip.k, 0)),
                     s.p_d_rand.eq(s.upcoming[16:16 + abits]),
                     s.p_limit.eq((sa.steps + 2)[:self.step_bits] == s.cfg_max_steps),
                     s.p_last.eq((sa.episode + 2)[:self.episode_bits] == s.cfg_episodes)]
        for target, cu in zip(s.p_targets, blk.coords):
            m.d.sync += target.eq(Cat(Mux(cu.bump, sa.b, cu.tb), Mux(cu.bump, sa.a, cu.ta)))

    def _drive_b_to_a(self, m, s):
        """The turn, stage B -> stage A: the agent after its step into ``sa``, its phase advanced."""
        # The position, step count, limit flag and decoded draw are written whatever the phase (in
        # WAIT, PRIME and DONE they are not used, and a FRESH step restarts them), so that only the
        # phase, the PRNG and (in WAIT, where it must stay the start cell for the PRIME pass)
        # start_next depend on it.
        sa, sb, p_ends, col_bits = s.sa, s.sb, s.p_ends, self.memmap.col_bits
        restart_step = p_ends | (sb.phase == FRESH)
        m.d.sync += [sa.agent.eq(sb.agent), sa.a.eq(s.nxt[col_bits:]), sa.b.eq(s.nxt[:col_bits]),
                     sa.steps.eq(Mux(restart_step, 0, sb.steps + 1)),
                     sa.at_limit.eq(Mux(restart_step, s.cfg_max_steps == 1, s.p_limit)),
                     sa.explore.eq(s.p_explore), sa.k_eff.eq(s.p_k), sa.slipped_rand.eq(s.p_rand),
                     sa.start_next.eq(s.start_next),    # in WAIT still the start cell for the PRIME pass
                     sa.prng.eq(Mux(sb.phase == WAIT0, sb.prng, s.sb_advanced)),
                     sa.d_explore.eq(s.p_d_explore), sa.d_k.eq(s.p_d_k), sa.d_rand.eq(s.p_d_rand),
                     sa.episode.eq(Mux(p_ends, sb.episode + 1, sb.episode)),
                     sa.last_episode.eq(Mux(p_ends, s.p_last, sb.last_episode))]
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
            m.d.sync += s.running.eq(0)
