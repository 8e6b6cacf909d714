"""TwoAgentAccelerator: two agents over one pipelined datapath, a step every two cycles each (docs/spec.md 4.3)."""

from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal
from qaccel.prng import AGENT_SEED_XOR, START_DRAWS
from qaccel.tiles import Tile

from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.env_sram import TILE_BITS, EnvSRAM
from gateware.blocks.action_sram import ActionSRAM
from gateware.blocks.epsilon_greedy import EPSILON_BITS, EpsilonGreedy
from gateware.blocks.prng import xorshift32_expr
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.select import onehot, select, select_onehot
from gateware.blocks.slip import Slip, drive_slipped_action
from gateware.blocks.start_draw import StartDraw
from gateware.tops.pipelined import TopOptions, top_from_image
from gateware.tops.thesis import QAccelerator, drive_write_ports_and_status

#: The phases of an agent: WAIT0 (agent 1's first pass, stage B only), WAIT (its first draw decoded),
#: PRIME (the first step's draw decoded into its move), FRESH (the first step), RUN, DONE; with
#: exploring starts BEGIN (in FRESH's place: the first draw is read) and DRAW (a drawn cell is tested).
WAIT0, WAIT, PRIME, FRESH, RUN, DONE, BEGIN, DRAW = range(8)


@dataclass(frozen=True)
class TwoAgentBlocks:
    """The classes (or any factories) :class:`TwoAgentAccelerator` builds its blocks with.

    The verification hook of :class:`gateware.tops.thesis.Blocks` for the two-agent top, whose
    counters, comparators and PRNG are its own registers and expressions, not blocks: the default
    is the real blocks; one field per kind of block instance, called with the real class's
    arguments: ``env_sram(rows, cols, env_init, sync_read=True)``, ``action_sram(rows, cols,
    n_actions, value_bits, policy_init, sync_read=True)``, ``policy(n_actions)``,
    ``slip(n_actions)`` and ``coord_unit(rows, cols, n_actions)`` (for each of ``coord_0`` ..
    ``coord_{n-1}`` and ``coord_start_0`` .., each given a constant action); with walls ``env_sram``
    gets ``tile_bits=3``; with exploring starts ``start_draw(rows, cols)``.
    """

    env_sram: Callable = EnvSRAM
    action_sram: Callable = ActionSRAM
    policy: Callable = EpsilonGreedy
    slip: Callable = Slip
    coord_unit: Callable = CoordUnit
    start_draw: Callable = StartDraw


class _Agent:
    """The registers of one agent's state, as one copy of the two-deep ring (see the class below);
    ``n`` targets kept with ``walls``, the drawn cells and the draw count with ``random_starts``."""

    def __init__(self, name, mm, abits, episode_bits, step_bits, n=0, walls=False, random_starts=False):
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
        self.random_starts = random_starts
        if walls:           # where the agent's last move was made from (a blocked move stays there)
            self.from_pos, self.from_action = sig(mm.addr_bits, "from_pos"), sig(abits, "from_action")
            self.from_tile = sig(1, "from_tile")
            self.from_targets = [sig(mm.addr_bits, f"from_target_{c}") for c in range(n)]
        if random_starts:   # the cells of the draw in prng (d_cell) and of the move's (cell); draws - 1
            self.d_cell, self.cell = sig(mm.addr_bits, "d_cell"), sig(mm.addr_bits, "cell")
            self.draws = sig((START_DRAWS - 1).bit_length(), "draws")

    def fields(self):
        """The registers the ring copies from stage A to stage B as they are, in that order."""
        return [self.phase, self.agent, self.a, self.b, self.at_limit, self.last_episode, self.steps,
                self.episode, self.prng, self.d_explore, self.d_k, self.d_rand, self.explore, self.k_eff,
                self.slipped_rand, self.start_next] + ([self.d_cell, self.cell, self.draws] if self.random_starts
                                                       else [])

    def kept(self):
        """With walls: the registers of where the move was made from (position, policy action, tile,
        targets), in the order of :meth:`TwoAgentAccelerator._drive_stage_a`'s ``s.pos``."""
        return [self.from_pos, self.from_action, self.from_tile, *self.from_targets]


class TwoAgentAccelerator(QAccelerator, TopOptions):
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

    **Walls** (``walls=True``, docs/spec.md section 11.1): when stage A reads ``W`` at the agent's
    position (``blocked``), the move it came from is blocked, and stage A takes instead the
    position, policy action, tile and targets of the cell the move was made from, kept in the
    agent's ring registers ``from_*`` (the start's after a move from the start). No pass is added.

    **Exploring starts** (``random_starts=True``, section 11.2; the input ``random_starts`` 1 at the
    start): each agent draws its own starts from its own PRNG, a draw per pass (two cycles of the
    agent). The pass that would take a move from the start (the episode's end, and the pass after
    PRIME: phase BEGIN) reads the drawn cell instead; the next pass (phase DRAW) tests its tile:
    free, it takes the episode's first step from there (as FRESH); not free, it reads the next
    draw; after a 16th draw that is not free it takes the move from ``start_a``/``start_b`` (the
    fallback cell the host puts there). The cells are decoded from the agent's PRNG beside its
    other draws (a :class:`~gateware.blocks.start_draw.StartDraw` in stage B). With D0 and D1 the
    agents' draws, **cycles = max(2 (N0 + D0) + 9, 2 (N1 + D1) + 10)**.
    """

    AGENT_BITS = 1
    agents = 2
    BLOCKS = TwoAgentBlocks
    #: docs/spec.md section 11 features this top runs (:func:`gateware.tops.thesis.top_features`).
    FEATURES = frozenset({"walls", "random_starts"})

    def __init__(self, rows, cols, n_actions, value_bits, *, trace=False, walls=False, random_starts=False,
                 **kwargs):
        if trace:
            raise ValueError("TwoAgentAccelerator: no trace port")
        self._set_options(walls, random_starts)
        super().__init__(rows, cols, n_actions, value_bits, trace=False, **kwargs)
        self._keep_options()

    @classmethod
    def from_image(cls, image, *, episode_bits=8, step_bits=8, trace=True, dynamic=True, ecc="none",
                   random_starts=False):
        """A top sized for the :class:`qaccel.pack.Image` ``image``
        (:func:`~gateware.tops.pipelined.top_from_image`; ``trace`` must be False)."""
        return top_from_image(cls, image, episode_bits=episode_bits, step_bits=step_bits, trace=trace,
                              dynamic=dynamic, ecc=ecc, random_starts=random_starts)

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
        env_options = {"sync_read": True, "tile_bits": self.tile_bits} if self.walls else {"sync_read": True}
        made = {"env_sram": blk.env_sram(self.rows, self.cols, self.env_init, **env_options),
                "action_sram": blk.action_sram(self.rows, self.cols, n, self.value_bits, self.policy_init,
                                               sync_read=True),
                "policy": blk.policy(n),        # for its explore output on a draw
                "slip": blk.slip(n)}            # for its k output on a draw
        for code in range(n):
            made[f"coord_{code}"] = blk.coord_unit(self.rows, self.cols, n)
            made[f"coord_start_{code}"] = blk.coord_unit(self.rows, self.cols, n)
        if self.has_random_starts:
            made["start_draw"] = blk.start_draw(self.rows, self.cols)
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
        options = (n, self.walls, self.has_random_starts)
        sa = _Agent("sa", mm, abits, self.episode_bits, self.step_bits, *options)   # the agent in stage A
        sb = _Agent("sb", mm, abits, self.episode_bits, self.step_bits, *options)   # the agent in stage B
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
        if self.has_random_starts:
            cfg_inputs["random_starts"] = Signal(name="cfg_random")
        return SimpleNamespace(
            start_tile=Signal(name="start_tile"),            # walls: bit 0 of the start cell's tile
            p_draw=Signal(name="p_draw"),                    # exploring starts: stage B reads a drawn cell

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
        # where the agent is, the policy action and the tile there, and every action's target from there
        s.pos = [Cat(sa.b, sa.a), blk.action_sram.action, tile]
        s.pos += [Cat(Mux(cu.bump, sa.b, cu.tb), Mux(cu.bump, sa.a, cu.ta)) for cu in blk.coords]
        if self.walls:                    # W there: the move was blocked, the agent is where it came from
            blocked = Signal(name="blocked")
            m.d.comb += blocked.eq((sa.phase == RUN) & tile[2])
            s.pos = [Mux(blocked, kept, here) for kept, here in zip(sa.kept(), s.pos)]
        slipped_pol = Signal(abits)
        drive_slipped_action(m, self.actions, s.pos[1], sa.k_eff, 1, slipped_pol)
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
        if self.has_random_starts:        # BEGIN, an episode's end or a cell not free: read a drawn cell
            drawing, not_free = sa.phase == DRAW, tile[1:] != 0
            fallback = drawing & not_free & (sa.draws == START_DRAWS - 1)   # then the move from the start
            s.draw_a = s.cfg_inputs["random_starts"] & ((sa.phase == BEGIN) | s.ends_a | (drawing & not_free & ~fallback))
            s.restart_a = s.restart_a | fallback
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
        reset_mux = Mux(s.p_restart, sb.start_next, from_pos)
        m.d.comb += nxt.eq(Mux(s.p_draw, sb.cell, reset_mux) if self.has_random_starts else reset_mux)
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
            self._drive_b_to_a(m, blk, s)
        # The start cell's word, read in the WAIT passes, is at the SRAM output in both PRIME passes
        # (cycles 4 and 5 of a run, cycle 0 the start edge's: no record can be waiting then, so no
        # stall); latched there,
        # its enable from the phase register alone.
        with m.If(s.running & (s.sa.phase == PRIME)):
            m.d.sync += s.start_action.eq(blk.action_sram.action)
            if self.walls:
                m.d.sync += s.start_tile.eq(s.tile[0])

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
        m.d.sync += [s.p_ends.eq(s.ends_a), s.p_goal.eq(s.tile == int(Tile.E)), s.p_tile.eq(s.pos[2]),
                     s.p_exec.eq(s.exec_a),
                     s.p_explore.eq(sa.d_explore), s.p_k.eq(s.k_next), s.p_rand.eq(s.rand_next),
                     s.p_keep.eq(s.keep_a), s.p_restart.eq(s.restart_a),
                     s.p_start_oh.eq(Mux(s.keep_a, 0, onehot(Mux(sa.d_explore, s.rand_next, s.start_slipped), n))),
                     s.p_d_explore.eq(blk.policy.explore), s.p_d_k.eq(Mux(s.cfg_slippery, blk.slip.k, 0)),
                     s.p_d_rand.eq(s.upcoming[16:16 + abits]),
                     s.p_limit.eq((sa.steps + 2)[:self.step_bits] == s.cfg_max_steps),
                     s.p_last.eq((sa.episode + 2)[:self.episode_bits] == s.cfg_episodes)]
        m.d.sync += [target.eq(here) for target, here in zip(s.p_targets, s.pos[3:])]
        if self.walls:                    # where the move is made from, unless from the start (see B -> A)
            m.d.sync += [kept.eq(here) for kept, here in zip(sb.kept(), s.pos[:2] + [s.pos[2][0]] + s.pos[3:])]
        if self.has_random_starts:
            m.d.sync += s.p_draw.eq(s.draw_a)

    def _drive_b_to_a(self, m, blk, s):
        """The turn, stage B -> stage A: the agent after its step into ``sa``, its phase advanced."""
        # The position, step count, limit flag and decoded draw are written whatever the phase (in
        # WAIT, PRIME and DONE they are not used, and a FRESH step restarts them), so that only the
        # phase, the PRNG and (in WAIT, where it must stay the start cell for the PRIME pass)
        # start_next depend on it.
        sa, sb, p_ends, col_bits = s.sa, s.sb, s.p_ends, self.memmap.col_bits
        restart_step = p_ends | (sb.phase == FRESH)
        if self.has_random_starts:        # a DRAW pass that takes a step takes the episode's first
            restart_step = restart_step | (sb.phase == DRAW)
        m.d.sync += [sa.agent.eq(sb.agent), sa.a.eq(s.nxt[col_bits:]), sa.b.eq(s.nxt[:col_bits]),
                     sa.steps.eq(Mux(restart_step, 0, sb.steps + 1)),
                     sa.at_limit.eq(Mux(restart_step, s.cfg_max_steps == 1, s.p_limit)),
                     sa.explore.eq(s.p_explore), sa.k_eff.eq(s.p_k), sa.slipped_rand.eq(s.p_rand),
                     sa.start_next.eq(s.start_next),    # in WAIT still the start cell for the PRIME pass
                     sa.prng.eq(Mux(sb.phase == WAIT0, sb.prng, s.sb_advanced)),
                     sa.d_explore.eq(s.p_d_explore), sa.d_k.eq(s.p_d_k), sa.d_rand.eq(s.p_d_rand),
                     sa.episode.eq(Mux(p_ends, sb.episode + 1, sb.episode)),
                     sa.last_episode.eq(Mux(p_ends, s.p_last, sb.last_episode))]
        if self.walls:                    # a move from the start was made from the start cell
            start = [Cat(s.cfg_start_b, s.cfg_start_a), s.start_action, s.start_tile, *s.start_targets]
            m.d.sync += [k.eq(Mux(s.p_restart, st, kb)) for k, st, kb in zip(sa.kept(), start, sb.kept())]
        if self.has_random_starts:        # the drawn cells, advanced with the PRNG (d_cell from sb.prng,
            sd = blk.start_draw           # the draw after the agent's last: its d_* in stage A)
            m.d.comb += sd.r.eq(sb.prng)
            m.d.sync += [sa.cell.eq(sb.d_cell), sa.d_cell.eq(Cat(sd.b, sd.a)),
                         sa.draws.eq(Mux(sb.phase == DRAW, sb.draws + 1, 0))]
        self._drive_phases(m, s)

    def _drive_phases(self, m, s):
        """The turn, stage B -> stage A: the agent's phase advanced (BEGIN and DRAW with exploring
        starts); the run's end."""
        sa, sb, p_ends, rs = s.sa, s.sb, s.p_ends, self.has_random_starts
        with m.Switch(sb.phase):
            with m.Case(WAIT0):
                m.d.sync += sa.phase.eq(WAIT)
            with m.Case(WAIT):
                m.d.sync += sa.phase.eq(PRIME)
            with m.Case(PRIME):
                m.d.sync += sa.phase.eq(Mux(s.cfg_inputs["random_starts"], BEGIN, FRESH) if rs else FRESH)
            with m.Case(FRESH):
                m.d.sync += sa.phase.eq(RUN)
            with m.Case(RUN):
                m.d.sync += sa.phase.eq(Mux(p_ends & sb.last_episode, DONE, Mux(s.p_draw, DRAW, RUN) if rs else RUN))
            if rs:
                with m.Case(BEGIN):
                    m.d.sync += sa.phase.eq(DRAW)
                with m.Case(DRAW):
                    m.d.sync += sa.phase.eq(Mux(s.p_draw, DRAW, RUN))
            with m.Default():
                m.d.sync += sa.phase.eq(DONE)
        with m.If(p_ends & sb.last_episode & (sa.phase == DONE)):   # the other agent finished before
            m.d.sync += s.running.eq(0)
