"""PipelinedAccelerator: the inference top with block-RAM reads and a short step path (docs/spec.md 4.2)."""

from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal

from qaccel.tiles import Tile

from gateware.ecc.status import drive_ecc_status, drive_episode_mark
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.slip import drive_slipped_action
from gateware.tops.thesis import QAccelerator, drive_write_ports_and_status

#: The names of :attr:`PipelinedAccelerator.registers`: those of the thesis top and the pipeline's own.
PIPELINE_REGISTERS = ("a", "b", "running", "started", "wr_ignored", "cfg_episodes", "cfg_max_steps",
                      "cfg_start_a", "cfg_start_b", "cfg_epsilon", "cfg_slippery",
                      "prime", "fresh", "at_limit", "last_episode", "start_action")


class PipelinedAccelerator(QAccelerator):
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

    ``blocks`` (the verification hook) is called as for the thesis top, except
    ``env_sram(rows, cols, env_init, sync_read=True)`` and ``action_sram(..., policy_init,
    sync_read=True)``; ``coord_unit`` builds ``coord_0`` .. ``coord_{n-1}`` (from the position)
    and ``coord_start_0`` .. (from the start), each with a constant action.
    :attr:`registers` has the keys :data:`PIPELINE_REGISTERS` (``a``, ``b``: the stage-2 position).

    With ``ecc`` (docs/spec.md section 10.2) the uses counted are the environment word in stage 2
    of every step, the policy word in stage 1 of every step from the position, and the start
    cell's word, latched with its verdict, at every step from the start (whose uncorrectable
    verdict thus marks every episode).
    """

    def elaborate(self, platform):
        """The two-stage top (class docstring): blocks, registers, stages 2 and 1, draws, control, record."""
        m = Module()
        blk = self._add_blocks(m)
        s = self._new_registers()
        s.busy, s.accept = self._drive_busy(m, s.running | (s.prime != 0))
        self._drive_stage_2(m, blk, s)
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

    def _add_blocks(self, m):
        """The blocks as submodules of ``m``, by name; ``coords``/``start_coords``: CoordUnits by action."""
        blk, n = self.blocks, self.n_actions
        made = self._memory_and_policy_blocks(sync_read=True)
        for code in range(n):
            made[f"coord_{code}"] = blk.coord_unit(self.rows, self.cols, n)
            made[f"coord_start_{code}"] = blk.coord_unit(self.rows, self.cols, n)
        made.update(self._counter_blocks())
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
        return s

    def _drive_stage_2(self, m, blk, s):
        """Stage 2, the previous step's tile decides: sets ``s.tile ends stall check take``."""
        results = self.results
        s.tile = tile = blk.env_sram.rd.data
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

    def _drive_stage_1(self, m, blk, s):
        """Stage 1, the step to the SRAMs' read address: sets ``s.pol_action exec_pos nxt executed``."""
        # Every action's target from the position is ready before the policy word is (one
        # CoordUnit per action code); the policy action, slipped, only selects among them. A step
        # from the start has its next position ready in a register (start_next).
        mm, abits = self.memmap, self.actions.bits
        s.pol_action = pol_action = blk.action_sram.action
        s.exec_pos = exec_pos = Signal(abits, name="exec_pos")
        if self.dynamic:
            slipped_pol = Signal(abits, name="slipped_pol")
            drive_slipped_action(m, self.actions, pol_action, s.k_eff, 1, slipped_pol)
            m.d.comb += exec_pos.eq(Mux(s.explore, s.slipped_rand, slipped_pol))
        else:
            m.d.comb += exec_pos.eq(pol_action)
        from_pos = Signal(mm.addr_bits, name="from_pos")  # (a << col_bits) | b after a step from the position
        target = 0                       # a Mux chain, not a Switch: see drive_slipped_action
        for code, cu in enumerate(blk.coords):
            m.d.comb += [cu.a.eq(s.a), cu.b.eq(s.b), cu.action.eq(code)]
            target = Mux(exec_pos == code, Cat(Mux(cu.bump, s.b, cu.tb), Mux(cu.bump, s.a, cu.ta)), target)
        m.d.comb += from_pos.eq(target)
        s.nxt = nxt = Signal(mm.addr_bits, name="nxt")   # the next position: the SRAMs' read address
        m.d.comb += nxt.eq(Mux(s.ends | (s.prime == 1), s.start_next, from_pos))   # the reset mux
        s.executed = Mux(s.ends, s.exec_start, exec_pos)
        for sram in (blk.env_sram, blk.action_sram):
            m.d.comb += [sram.rd.addr.eq(nxt), sram.rd.en.eq((s.prime == 1) | s.take)]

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
            exec_start_next = s.start_action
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
        with m.Elif(s.prime == 1):
            m.d.sync += s.prime.eq(2)
            for target, cu in zip(s.start_targets, blk.start_coords):
                m.d.sync += target.eq(Cat(Mux(cu.bump, s.cfg_start_b, cu.tb), Mux(cu.bump, s.cfg_start_a, cu.ta)))
        with m.Elif(s.prime == 2):
            m.d.sync += [s.prime.eq(0), s.running.eq(1), s.fresh.eq(1), s.start_action.eq(s.pol_action)]
        with m.Elif(s.running):
            with m.If(s.take):
                m.d.sync += [s.a.eq(s.nxt[mm.col_bits:]), s.b.eq(s.nxt[:mm.col_bits]), s.fresh.eq(0),
                             s.prev_action.eq(s.executed),
                             s.at_limit.eq(Mux(s.ends | s.fresh, s.cfg_max_steps == 1, blk.cmp_step_limit.eq))]
            with m.If(s.check & s.ends):
                m.d.sync += s.last_episode.eq(blk.cmp_last_episode.eq)
                with m.If(s.last_episode):
                    m.d.sync += s.running.eq(0)

    def _drive_record(self, m, blk, s):
        """The record register, loaded when the step in stage 2 ends an episode, and the ECC status if any."""
        act, env, check, take, ends = blk.action_sram, blk.env_sram, s.check, s.take, s.ends
        mark = None
        if self.ecc != "none":          # docs/spec.md section 10.2: the words each step uses
            start_flags = [Signal(name="start_corrected"), Signal(name="start_uncorrectable")]
            with m.If(s.prime == 2):     # the start cell's word, latched for every step from the start
                m.d.sync += [start_flags[0].eq(act.ecc_corrected), start_flags[1].eq(act.ecc_uncorrectable)]
            uses = [check, take & ~ends, take & ends]   # stage 2, stage 1 from the position, from the start
            corrected = [u & f for u, f in zip(uses, (env.ecc_corrected, act.ecc_corrected, start_flags[0]))]
            bad = [u & f for u, f in zip(uses, (env.ecc_uncorrectable, act.ecc_uncorrectable, start_flags[1]))]
            drive_ecc_status(m, self, s.accept, corrected, bad, registered=True)
            mark = drive_episode_mark(m, s.accept, bad[0] | bad[1], check & ends, bad[2])
        drive_record_register(m, self.results, check & ends, blk.episode_counter.count, s.tile,
                              blk.step_counter.next, blk.cmp_goal.eq, mark)

    def _drive_trace(self, m, blk, s):
        """The ``trace`` port: the step in stage 2, in the cycle it completes (``valid`` = ``check``)."""
        abits = self.actions.bits
        tr = self.trace
        m.d.comb += [tr.valid.eq(s.check), tr.episode.eq(blk.episode_counter.count),
                     tr.step.eq(blk.step_counter.next),
                     tr.a.eq(s.a), tr.b.eq(s.b), tr.action.eq(s.prev_action), tr.tile.eq(s.tile)]
        # the chosen action (before the slip), for the trace only: registers synthesis never sees
        prev_chosen = Signal(abits, name="prev_chosen")
        chosen = s.executed
        if self.dynamic:
            rand_0 = Signal(abits, name="rand_0")             # the current step's random action, unslipped
            chosen_start = Signal(abits, name="chosen_start")  # the chosen action of a step from the start
            with m.If(s.load_0):
                m.d.sync += [rand_0.eq(s.rand_1), chosen_start.eq(Mux(s.explore_1, s.rand_1, s.start_action))]
            chosen = Mux(s.ends, chosen_start, Mux(s.explore, rand_0, s.pol_action))
        with m.If(s.running & s.take):
            m.d.sync += prev_chosen.eq(chosen)
        m.d.comb += tr.chosen.eq(prev_chosen)
