"""PipelinedAccelerator: the inference top with block-RAM reads and a short step path (docs/spec.md 4.2)."""

from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import In, Out

from qaccel.prng import START_DRAWS
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS, Tile

from gateware.ecc.status import drive_ecc_status, drive_episode_mark
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.slip import drive_slipped_action
from gateware.blocks.start_draw import StartDraw, is_free
from gateware.tops.thesis import QAccelerator, drive_write_ports_and_status

#: The names of :attr:`PipelinedAccelerator.registers`: those of the thesis top and the pipeline's own.
PIPELINE_REGISTERS = ("a", "b", "running", "started", "wr_ignored", "cfg_episodes", "cfg_max_steps",
                      "cfg_start_a", "cfg_start_b", "cfg_epsilon", "cfg_slippery",
                      "prime", "fresh", "at_limit", "last_episode", "start_action")


class TopOptions(wiring.Component):
    """The ports the options of docs/spec.md section 11 give an inference top: a base placed after
    :class:`~gateware.tops.thesis.QAccelerator` in the top's bases, so that it receives the thesis
    top's members and adds to them before :class:`amaranth.lib.wiring.Component` makes the ports.

    With ``tile_bits`` 3 (a map with walls, section 11.1) ``env_wr`` takes 3-bit words; with
    exploring starts (section 11.2) the top has the input ``random_starts`` (``In(1)``, latched at
    the accepted ``start``: 1 draws every episode's start, 0 runs from ``start_a``/``start_b`` as
    section 4). Without options the members are the thesis top's, in their order.
    """

    def __init__(self, members, *, src_loc_at=0):
        tile_bits, random_starts = self._options
        members = dict(members)
        if tile_bits != TILE_BITS:
            members["env_wr"] = Out(memory.WritePort.Signature(addr_width=self.memmap.addr_bits, shape=tile_bits))
        if random_starts:
            members.setdefault("random_starts", In(1))
        super().__init__(members, src_loc_at=src_loc_at + 1)

    def _set_options(self, walls, random_starts):
        """Keep both options for :meth:`__init__` (before the top's base's ``__init__``)."""
        self._options = (WALL_TILE_BITS if walls else TILE_BITS, bool(random_starts))

    def _keep_options(self):
        """The options as attributes (after the base's ``__init__``): ``tile_bits`` (2, or 3 with
        walls), ``walls`` and ``has_random_starts``."""
        self.tile_bits, self.has_random_starts = self._options
        self.walls = self.tile_bits != TILE_BITS


def top_from_image(cls, image, *, random_starts=False, **options):
    """The top ``cls`` sized for the :class:`qaccel.pack.Image` ``image``, its SRAMs initialised from
    ``image.env`` and ``image.policy``, with walls when ``image.tile_bits`` is 3 and exploring starts
    with ``random_starts``; ``options`` (``episode_bits``, ``step_bits``, ``trace``, ``dynamic``,
    ``ecc``) go to ``cls`` as they are."""
    mm = image.memmap
    return cls(mm.rows, mm.cols, image.n_actions, image.value_bits, env_init=image.env, policy_init=image.policy,
               walls=image.tile_bits == WALL_TILE_BITS, random_starts=random_starts, src_loc_at=2, **options)


class PipelinedAccelerator(QAccelerator, TopOptions):
    """The accelerator of :class:`~gateware.tops.thesis.QAccelerator` -- the same parameters, ports,
    records and behaviour (docs/spec.md sections 4-7) -- with both SRAMs read synchronously, as
    block RAM is read, and the step split over two pipeline stages (docs/spec.md section 4.2).

    The next position drives both SRAMs' read addresses directly (as FAQ does for its block
    RAM), so in each cycle the words at the position of the previous step are at the memories'
    outputs:

    * **stage 2** of the previous step: its tile (environment SRAM output) against ``O``/``E``
      and the registered step-limit flag -> ``ends``; the record; the trace;
    * **stage 1** of the current step: the policy action (policy SRAM output), slipped by the
      registered slip draw, or the registered random action when exploring, selects one of the
      targets of the position computed beforehand (one :class:`~gateware.blocks.coord_unit.CoordUnit`
      per action code); when ``ends``, the reset mux takes instead the registered position a
      step from the start makes (the start cell's policy action is latched at the run's first
      step, the start's targets at its second cycle). The result is the SRAMs' read address.

    The step's critical path: SRAM output -> slip -> target select -> reset mux -> SRAM address
    (and SRAM output -> a tile compare -> ``ends`` -> the reset mux, the step enable). The
    draws are decoded two steps ahead (:class:`~gateware.blocks.epsilon_greedy.EpsilonGreedy` and
    :class:`~gateware.blocks.slip.Slip` serve only for their ``explore`` and ``k`` outputs on the PRNG
    register, which runs two draws ahead), and the step-limit and last-episode comparisons one
    step ahead (``cmp_step_limit`` compares ``count + 2`` with ``max_steps``,
    ``cmp_last_episode`` ``count + 2`` with ``episodes``).

    Timing (docs/spec.md section 8.2): one step per clock cycle. Edge 0 samples ``start``;
    cycle 1 reads the start cell, cycle 2 latches its action; the first step is taken in cycle
    3; with a consumer that is always ready ``cycles = steps + 5``. A record is ``valid`` two
    cycles after its episode's last step was taken. While the output is full and ``ready`` is 0,
    the pipeline holds when the step in stage 2 ends an episode (PRNG and counters included);
    otherwise it goes on. The ``trace`` port reports each step in its stage-2 cycle (``valid``
    once per step, the fields of the thesis top's).

    **Walls** (``walls=True``, 3-bit tiles, docs/spec.md section 11.1): a move is sent to its target as
    before; when stage 2 reads ``W`` there (``blocked``), the step stays where it was taken from:
    the position, the policy action, the tile and the targets of stage 1 are those of the step
    before, kept in ``from_*`` registers at each step (the start's at a step from the start: the
    start cell's tile is latched with its action). A blocked move costs no cycle: ``cycles`` is
    unchanged. Stage 1 selects the step from the kept registers beside the step from the SRAM
    outputs (its own slip and target select, from registers alone) and ``blocked`` picks one: one
    2:1 mux more on the step's path (OSU018, 8x8 map: 355 -> 335 MHz).

    **Exploring starts** (``random_starts=True``, section 11.2; the PRNG is present even with
    ``dynamic=False``): with the input ``random_starts`` 1 at the start, each episode's start is
    drawn. A :class:`~gateware.blocks.start_draw.StartDraw` decodes the PRNG register (two draws
    ahead) into cells, beside the epsilon and slip draws. The cycle that would take the step from
    the start (the episode's end, or the run's cycle 3) reads the first drawn cell instead; in the
    next cycle its tile is tested: free, that cycle takes the episode's first step from it (as
    the run's first step); not free, it reads the next draw. When the 16th draw is not free the
    step is the one from ``start_a``/``start_b``, the fallback cell the host puts there (its
    action and targets are latched as a fixed start's). **Each draw takes one cycle**, the PRNG
    advancing once per draw: ``cycles = steps + 5 + draws`` (draws 1..16 per episode).

    ``blocks`` (the verification hook) is called as for the thesis top, except
    ``env_sram(rows, cols, env_init, sync_read=True)`` (and ``tile_bits=3`` with walls) and
    ``action_sram(..., policy_init, sync_read=True)``; ``coord_unit`` builds ``coord_0`` ..
    ``coord_{n-1}`` (from the position) and ``coord_start_0`` .. (from the start), each with a
    constant action; ``start_draw`` (if the hook has that field; else :class:`StartDraw`) is called
    ``(rows, cols)``. :attr:`registers` has the keys :data:`PIPELINE_REGISTERS` (``a``, ``b``: the
    stage-2 target, a wall's cell for a blocked move).

    With ``ecc`` (docs/spec.md section 10.2) the uses counted are the environment word in stage 2
    of every step, the policy word in stage 1 of every step from the position, and the start
    cell's word, latched with its verdict, at every step from the start (whose uncorrectable
    verdict thus marks every episode). A blocked step's policy word is the one kept in ``from_*``
    with its verdict; a drawn cell's environment word is a use in its test cycle.
    """

    #: docs/spec.md section 11 features this top runs (:func:`gateware.tops.thesis.top_features`).
    FEATURES = frozenset({"walls", "random_starts"})

    def __init__(self, rows, cols, n_actions, value_bits, *, walls=False, random_starts=False, **kwargs):
        self._set_options(walls, random_starts)
        super().__init__(rows, cols, n_actions, value_bits, **kwargs)
        self._keep_options()

    @classmethod
    def from_image(cls, image, *, episode_bits=8, step_bits=8, trace=True, dynamic=True, ecc="none",
                   random_starts=False):
        """A top sized for the :class:`qaccel.pack.Image` ``image``: :func:`top_from_image`."""
        return top_from_image(cls, image, episode_bits=episode_bits, step_bits=step_bits, trace=trace,
                              dynamic=dynamic, ecc=ecc, random_starts=random_starts)

    def elaborate(self, platform):
        """The two-stage top (class docstring): blocks, registers, stages 2 and 1, draws, control, record."""
        m = Module()
        blk = self._add_blocks(m)
        s = self._new_registers()
        s.busy, s.accept = self._drive_busy(m, s.running | (s.prime != 0))
        self._drive_stage_2(m, blk, s)
        self._drive_start_draws(m, s)
        self._drive_stage_1(m, blk, s)
        self._drive_draws(m, blk, s)
        self._drive_counters(m, blk, s)
        self._drive_control(m, blk, s)
        self._drive_record(m, blk, s)
        drive_write_ports_and_status(m, self, blk.env_sram, blk.action_sram, s.busy, s.started, s.wr_ignored,
                                     s.accept)
        if self.has_trace:
            self._drive_trace(m, blk, s)
        self.registers = {name: getattr(s, name) for name in PIPELINE_REGISTERS}
        self.instances = {name: inst for name, inst in vars(blk).items() if not isinstance(inst, list)}
        return m

    def _memories(self):
        """The two SRAMs (read synchronously; the environment's ``tile_bits`` wide) and the PRNG,
        epsilon-greedy and slip blocks (the PRNG also with exploring starts), by submodule name
        (:meth:`_add_blocks` adds the StartDraw after the counters)."""
        return self._memory_and_policy_blocks(sync_read=True, start_draw=False)

    def _add_blocks(self, m):
        """The blocks as submodules of ``m``, by name; ``coords``/``start_coords``: CoordUnits by action."""
        blk, n = self.blocks, self.n_actions
        made = self._memories()
        for code in range(n):
            made[f"coord_{code}"] = blk.coord_unit(self.rows, self.cols, n)
            made[f"coord_start_{code}"] = blk.coord_unit(self.rows, self.cols, n)
        made.update(self._counter_blocks())
        if self.has_random_starts:
            made["start_draw"] = getattr(blk, "start_draw", StartDraw)(self.rows, self.cols)
        for name, inst in made.items():
            m.submodules[name] = inst
        return SimpleNamespace(**made, coords=[made[f"coord_{code}"] for code in range(n)],
                               start_coords=[made[f"coord_start_{code}"] for code in range(n)])

    def _new_registers(self):
        """The thesis top's registers (``a``, ``b``: stage 2's), the pipeline's own and internal ones."""
        s = super()._new_registers()
        mm, abits, n = self.memmap, self.actions.bits, self.n_actions
        s.prime = Signal(2, name="prime")                 # 1: the SRAMs read the start cell; 2: its word is there
        s.fresh = Signal(name="fresh")                    # the current step is the run's first: no previous step
        s.at_limit = Signal(name="at_limit")              # the previous step's number == max_steps
        s.last_episode = Signal(name="last_episode")      # the previous step's episode is the run's last
        s.start_action = Signal(abits, name="start_action")   # the policy action of the start cell
        s.start_targets = [Signal(mm.addr_bits, name=f"start_target_{c}") for c in range(n)]
        # The next step's draw, decoded (from the PRNG register, two draws ahead of the step):
        s.explore_1 = Signal(name="explore_1")
        s.rand_1 = Signal(abits, name="rand_1")
        s.k_1 = Signal(2, name="k_1")
        # The current step's draw, decoded, and what follows from it alone:
        s.explore = Signal(name="explore")
        s.k_eff = Signal(2, name="k_eff")                 # the slip draw, 0 when not slippery
        s.slipped_rand = Signal(abits, name="slipped_rand")   # the executed action if exploring
        s.exec_start = Signal(abits, name="exec_start")   # the executed action of a step from the start
        s.start_next = Signal(mm.addr_bits, name="start_next")   # the position after a step from the start
        s.prev_action = Signal(abits, name="prev_action")   # executed action of the previous step (trace)
        if self.walls:      # where the step in stage 2 was taken from (a blocked move stays there)
            s.start_tile = Signal(name="start_tile")      # bit 0 of the start cell's tile (S 0, T 1)
            s.from_a, s.from_b = Signal(mm.row_bits, name="from_a"), Signal(mm.col_bits, name="from_b")
            s.from_action = Signal(abits, name="from_action")
            s.from_tile = Signal(name="from_tile")
            s.from_targets = [Signal(mm.addr_bits, name=f"from_target_{c}") for c in range(n)]
            s.from_flags = [Signal(name="from_corrected"), Signal(name="from_uncorrectable")]
            s.start_flags = [Signal(name="start_corrected"), Signal(name="start_uncorrectable")]
        if self.has_random_starts:
            s.cfg_random = Signal(name="cfg_random")      # the run draws its starts
            s.drawing = Signal(name="drawing")            # the SRAMs hold a drawn cell's words
            s.draws = Signal(4, name="draws")             # draws of this episode so far, minus 1
            s.cell_1 = Signal(mm.addr_bits, name="cell_1")   # the cell of the next draw
            s.cell_0 = Signal(mm.addr_bits, name="cell_0")   # the cell of the current draw
        return s

    def _drive_stage_2(self, m, blk, s):
        """Stage 2, the previous step's tile decides: sets ``s.tile ends stall check take``, and the
        position, tile and policy word after the step (``s.pos_*``: those the step came from when blocked)."""
        results = self.results
        s.tile = tile = blk.env_sram.rd.data
        # With walls the tile is 3 bits and the comparators take its low 2: W (0b100) is neither O nor E
        m.d.comb += [blk.cmp_obstacle.a.eq(tile), blk.cmp_obstacle.b.eq(int(Tile.O)),
                     blk.cmp_goal.a.eq(tile), blk.cmp_goal.b.eq(int(Tile.E))]
        s.ends = Signal(name="ends")
        m.d.comb += s.ends.eq(~s.fresh & (blk.cmp_obstacle.eq | blk.cmp_goal.eq | s.at_limit))
        s.stall = Signal(name="stall")   # its record cannot be stored yet
        m.d.comb += s.stall.eq(s.ends & results.valid & ~results.ready)
        s.check = Signal(name="check")
        m.d.comb += s.check.eq(s.running & ~s.fresh & ~s.stall)
        s.take = Signal(name="take")
        m.d.comb += s.take.eq(s.running & ~s.stall & ~(s.ends & s.last_episode))
        act = blk.action_sram
        flags = [act.ecc_corrected, act.ecc_uncorrectable] if self.ecc != "none" else []
        if self.walls:
            s.blocked = blocked = Signal(name="blocked")      # stage 2 reads W: the move is blocked
            m.d.comb += blocked.eq(~s.fresh & tile[2])
            s.pos_a, s.pos_b = Mux(blocked, s.from_a, s.a), Mux(blocked, s.from_b, s.b)
            s.pos_tile = Mux(blocked, s.from_tile, tile)
            s.pol_action = Signal(self.actions.bits, name="pos_action")
            m.d.comb += s.pol_action.eq(Mux(blocked, s.from_action, act.action))
            s.pos_flags = [Mux(blocked, f_from, f) for f_from, f in zip(s.from_flags, flags)]
        else:
            s.pos_a, s.pos_b, s.pos_tile, s.pol_action, s.pos_flags = s.a, s.b, tile, act.action, flags

    def _drive_start_draws(self, m, s):
        """The exploring starts' control: sets ``s.draw_next`` (this cycle reads a drawn cell),
        and ``s.from_start`` (the step in stage 1 is from ``start_a``/``start_b``). A draw, like a step,
        is a cycle with ``take``: the PRNG and the decoded draws advance."""
        s.from_start, s.draw_next = s.ends, None
        if not self.has_random_starts:
            return
        free = is_free(s.tile)
        begin = Signal(name="draw_begin")                 # the episode's first draw: at its start
        m.d.comb += begin.eq(s.cfg_random & ((s.fresh & ~s.drawing) | s.ends))
        s.fallback = Signal(name="draw_fallback")         # the 16th draw is not free either
        m.d.comb += s.fallback.eq(s.drawing & ~free & (s.draws == START_DRAWS - 1))
        s.draw_next = Signal(name="draw_next")
        m.d.comb += s.draw_next.eq(begin | (s.drawing & ~free & ~s.fallback))
        s.from_start = Signal(name="from_start")
        m.d.comb += s.from_start.eq(s.ends | s.fallback)

    def _drive_stage_1(self, m, blk, s):
        """Stage 1, the step to the SRAMs' read address: sets ``s.exec_pos nxt executed``."""
        # Every action's target from the position is ready before the policy word is (one
        # CoordUnit per action code); the policy action, slipped, only selects among them. A step
        # from the start has its next position ready in a register (start_next). With walls the
        # step from where a blocked move was made is selected beside it, from registers alone, and
        # ``blocked`` picks one of the two addresses: one mux level after the select.
        mm, abits = self.memmap, self.actions.bits
        s.exec_pos = exec_pos = Signal(abits, name="exec_pos")
        if self.walls:
            exec_here = self._executed(m, s, blk.action_sram.action, "here")
            exec_kept = self._executed(m, s, s.from_action, "kept")
            m.d.comb += exec_pos.eq(Mux(s.blocked, exec_kept, exec_here))
        elif self.dynamic:
            slipped_pol = Signal(abits, name="slipped_pol")
            drive_slipped_action(m, self.actions, s.pol_action, s.k_eff, 1, slipped_pol)
            m.d.comb += exec_pos.eq(Mux(s.explore, s.slipped_rand, slipped_pol))
        else:
            m.d.comb += exec_pos.eq(s.pol_action)
        from_pos = Signal(mm.addr_bits, name="from_pos")  # (a << col_bits) | b after a step from the position
        target = kept_target = 0         # a Mux chain, not a Switch: see drive_slipped_action
        s.pos_targets = []
        for code, cu in enumerate(blk.coords):
            m.d.comb += [cu.a.eq(s.a), cu.b.eq(s.b), cu.action.eq(code)]
            here = Cat(Mux(cu.bump, s.b, cu.tb), Mux(cu.bump, s.a, cu.ta))
            if self.walls:
                s.pos_targets.append(Mux(s.blocked, s.from_targets[code], here))
                target = Mux(exec_here == code, here, target)
                kept_target = Mux(exec_kept == code, s.from_targets[code], kept_target)
            else:
                s.pos_targets.append(here)
                target = Mux(exec_pos == code, here, target)
        m.d.comb += from_pos.eq(Mux(s.blocked, kept_target, target) if self.walls else target)
        s.nxt = nxt = Signal(mm.addr_bits, name="nxt")   # the next position: the SRAMs' read address
        reset_mux = Mux(s.from_start | (s.prime == 1), s.start_next, from_pos)   # the reset mux
        m.d.comb += nxt.eq(reset_mux if s.draw_next is None else Mux(s.draw_next, s.cell_0, reset_mux))
        s.executed = Mux(s.from_start, s.exec_start, exec_pos)
        for sram in (blk.env_sram, blk.action_sram):
            m.d.comb += [sram.rd.addr.eq(nxt), sram.rd.en.eq((s.prime == 1) | s.take)]

    def _executed(self, m, s, action, name):
        """The executed action of a step whose policy action is ``action``: slipped by the current
        draw, or the draw's random action when exploring (``dynamic``); a signal named ``exec_NAME``."""
        abits = self.actions.bits
        executed = Signal(abits, name=f"exec_{name}")
        if self.dynamic:
            slipped = Signal(abits, name=f"slipped_{name}")
            drive_slipped_action(m, self.actions, action, s.k_eff, 1, slipped)
            m.d.comb += executed.eq(Mux(s.explore, s.slipped_rand, slipped))
        else:
            m.d.comb += executed.eq(action)
        return executed

    def _drive_draws(self, m, blk, s):
        """The draws decoded ahead, the current step's loaded at ``s.load_0`` with the start's move."""
        abits = self.actions.bits
        s.load_0 = load_0 = Signal(name="load_0")   # the current step's decoded draw is loaded
        m.d.comb += load_0.eq((s.prime == 2) | s.take)
        if self.dynamic:
            pol, slip, prng = blk.policy, blk.slip, blk.prng
            m.d.comb += [pol.r.eq(prng.state), pol.epsilon.eq(s.cfg_epsilon), pol.policy_action.eq(0),
                         slip.r.eq(prng.state), slip.enable.eq(1), slip.action_in.eq(0),
                         prng.seed.eq(self.seed), prng.load.eq(s.accept),
                         prng.advance.eq((s.prime != 0) | s.take)]
            with m.If((s.prime != 0) | s.take):
                m.d.sync += [s.explore_1.eq(pol.explore), s.rand_1.eq(prng.state[16:16 + abits]),
                             s.k_1.eq(slip.k)]
            k_next = Mux(s.cfg_slippery, s.k_1, 0)
            rand_next = Signal(abits, name="rand_next")
            pol_next = Signal(abits, name="pol_next")
            drive_slipped_action(m, self.actions, s.rand_1, k_next, 1, rand_next)
            drive_slipped_action(m, self.actions, s.start_action, k_next, 1, pol_next)
            exec_start_next = Mux(s.explore_1, rand_next, pol_next)
            with m.If(load_0):
                m.d.sync += [s.explore.eq(s.explore_1), s.k_eff.eq(k_next), s.slipped_rand.eq(rand_next)]
        else:
            if self.has_random_starts:
                m.d.comb += [blk.prng.seed.eq(self.seed), blk.prng.load.eq(s.accept),
                             blk.prng.advance.eq((s.prime != 0) | s.take)]
            exec_start_next = s.start_action
        if self.has_random_starts:      # the drawn cells, decoded beside the draws
            sd = blk.start_draw
            m.d.comb += sd.r.eq(blk.prng.state)
            with m.If((s.prime != 0) | s.take):
                m.d.sync += s.cell_1.eq(Cat(sd.b, sd.a))
            with m.If(load_0):
                m.d.sync += s.cell_0.eq(s.cell_1)
        with m.If(load_0):
            m.d.sync += s.exec_start.eq(exec_start_next)
            with m.Switch(exec_start_next):
                for code, target in enumerate(s.start_targets):
                    with m.Case(code):
                        m.d.sync += s.start_next.eq(target)

    def _drive_counters(self, m, blk, s):
        """The counters' controls and their flags, one step ahead; the CoordUnits from the start."""
        sc, ec = blk.step_counter, blk.episode_counter
        m.d.comb += [
            sc.clr.eq(s.accept | (s.take & (s.ends | s.fresh))),
            sc.inc.eq(s.take),
            ec.clr.eq(s.accept),
            ec.inc.eq(s.check & s.ends),
            blk.cmp_step_limit.a.eq(sc.count + 2), blk.cmp_step_limit.b.eq(s.cfg_max_steps),
            blk.cmp_last_episode.a.eq(ec.count + 2), blk.cmp_last_episode.b.eq(s.cfg_episodes),
        ]
        for code, cu in enumerate(blk.start_coords):
            m.d.comb += [cu.a.eq(s.cfg_start_a), cu.b.eq(s.cfg_start_b), cu.action.eq(code)]

    def _drive_control(self, m, blk, s):
        """The configuration latch at ``accept``, the two priming cycles, then a step per cycle."""
        mm = self.memmap
        with m.If(s.accept):
            m.d.sync += [
                s.prime.eq(1), s.started.eq(1),
                s.a.eq(self.start_a), s.b.eq(self.start_b), s.start_next.eq(Cat(self.start_b, self.start_a)),
                s.cfg_episodes.eq(self.episodes), s.cfg_max_steps.eq(self.max_steps),
                s.cfg_start_a.eq(self.start_a), s.cfg_start_b.eq(self.start_b),
                s.cfg_epsilon.eq(self.epsilon), s.cfg_slippery.eq(self.slippery),
                s.last_episode.eq(self.episodes == 1),
            ]
            if self.has_random_starts:
                m.d.sync += [s.cfg_random.eq(self.random_starts), s.drawing.eq(0)]
        with m.Elif(s.prime == 1):
            m.d.sync += s.prime.eq(2)
            for target, cu in zip(s.start_targets, blk.start_coords):
                m.d.sync += target.eq(Cat(Mux(cu.bump, s.cfg_start_b, cu.tb), Mux(cu.bump, s.cfg_start_a, cu.ta)))
        with m.Elif(s.prime == 2):
            m.d.sync += [s.prime.eq(0), s.running.eq(1), s.fresh.eq(1), s.start_action.eq(blk.action_sram.action)]
            if self.walls:
                m.d.sync += s.start_tile.eq(s.tile[0])
        with m.Elif(s.running):
            with m.If(s.take):
                m.d.sync += [s.a.eq(s.nxt[mm.col_bits:]), s.b.eq(s.nxt[:mm.col_bits]),
                             s.fresh.eq(0 if s.draw_next is None else s.draw_next),
                             s.prev_action.eq(s.executed),
                             s.at_limit.eq(Mux(s.ends | s.fresh, s.cfg_max_steps == 1, blk.cmp_step_limit.eq))]
                self._take_walls_and_draws(m, s)
            with m.If(s.check & s.ends):
                m.d.sync += s.last_episode.eq(blk.cmp_last_episode.eq)
                with m.If(s.last_episode):
                    m.d.sync += s.running.eq(0)

    def _take_walls_and_draws(self, m, s):
        """At a step taken: where the step in stage 1 is from (walls), and the draw count (starts)."""
        if self.walls:
            here = [s.pos_a, s.pos_b, s.pol_action, s.pos_tile[0], *s.pos_targets]
            start = [s.cfg_start_a, s.cfg_start_b, s.start_action, s.start_tile, *s.start_targets]
            kept = [s.from_a, s.from_b, s.from_action, s.from_tile, *s.from_targets]
            if self.ecc != "none":
                here, start, kept = here + s.pos_flags, start + s.start_flags, kept + s.from_flags
            m.d.sync += [k.eq(Mux(s.from_start, st, h)) for k, st, h in zip(kept, start, here)]
        if self.has_random_starts:
            m.d.sync += [s.drawing.eq(s.draw_next), s.draws.eq(Mux(s.drawing, s.draws + 1, 0))]

    def _drive_record(self, m, blk, s):
        """The record register, loaded when the step in stage 2 ends an episode, and the ECC status if any."""
        act, env, check, take, ends = blk.action_sram, blk.env_sram, s.check, s.take, s.ends
        mark = None
        if self.ecc != "none":          # docs/spec.md section 10.2: the words each step uses
            start_flags = s.start_flags if self.walls else [Signal(name="start_corrected"),
                                                            Signal(name="start_uncorrectable")]
            with m.If(s.prime == 2):     # the start cell's word, latched for every step from the start
                m.d.sync += [start_flags[0].eq(act.ecc_corrected), start_flags[1].eq(act.ecc_uncorrectable)]
            if s.draw_next is None:      # stage 2, stage 1 from the position, from the start
                uses = [check, take & ~ends, take & ends]
            else:                        # and a drawn cell's test (its environment word)
                step = take & ~s.draw_next
                uses = [check | (s.running & s.drawing), step & ~s.from_start, step & s.from_start]
            corrected = [u & f for u, f in zip(uses, (env.ecc_corrected, s.pos_flags[0], start_flags[0]))]
            bad = [u & f for u, f in zip(uses, (env.ecc_uncorrectable, s.pos_flags[1], start_flags[1]))]
            drive_ecc_status(m, self, s.accept, corrected, bad, registered=True)
            if s.draw_next is None:
                mark = drive_episode_mark(m, s.accept, bad[0] | bad[1], check & ends, bad[2])
            else:                        # the fallback's step from the start is no episode's end
                mark = drive_episode_mark(m, s.accept, bad[0] | bad[1] | (bad[2] & ~ends), check & ends,
                                          bad[2] & ends)
        drive_record_register(m, self.results, check & ends, blk.episode_counter.count, s.pos_tile,
                              blk.step_counter.next, blk.cmp_goal.eq, mark)

    def _drive_trace(self, m, blk, s):
        """The ``trace`` port: the step in stage 2, in the cycle it completes (``valid`` = ``check``)."""
        abits = self.actions.bits
        tr = self.trace
        m.d.comb += [tr.valid.eq(s.check), tr.episode.eq(blk.episode_counter.count),
                     tr.step.eq(blk.step_counter.next),
                     tr.a.eq(s.pos_a), tr.b.eq(s.pos_b), tr.action.eq(s.prev_action), tr.tile.eq(s.pos_tile)]
        # the chosen action (before the slip), for the trace only: registers synthesis never sees
        prev_chosen = Signal(abits, name="prev_chosen")
        chosen = s.executed
        if self.dynamic:
            rand_0 = Signal(abits, name="rand_0")             # the current step's random action, unslipped
            chosen_start = Signal(abits, name="chosen_start")  # the chosen action of a step from the start
            with m.If(s.load_0):
                m.d.sync += [rand_0.eq(s.rand_1), chosen_start.eq(Mux(s.explore_1, s.rand_1, s.start_action))]
            chosen = Mux(s.from_start, chosen_start, Mux(s.explore, rand_0, s.pol_action))
        with m.If(s.running & s.take):
            m.d.sync += prev_chosen.eq(chosen)
        m.d.comb += tr.chosen.eq(prev_chosen)
