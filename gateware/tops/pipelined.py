"""PipelinedAccelerator: the inference top with block-RAM reads and a short step path (docs/spec.md 4.2)."""

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import wiring

from qaccel.tiles import Tile

from gateware.ecc.status import drive_ecc_status, drive_episode_mark
from gateware.blocks.env_sram import TILE_BITS
from gateware.blocks.policy import EPSILON_BITS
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
    draws are decoded two steps ahead (:class:`~gateware.blocks.policy.EpsilonGreedy` and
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
        m = Module()
        mm = self.memmap
        abits = self.actions.bits
        n = self.n_actions

        blk = self.blocks
        m.submodules.env_sram = env = blk.env_sram(self.rows, self.cols, self.env_init,
                                                   **self.sram_options(sync_read=True))
        m.submodules.action_sram = act = blk.action_sram(self.rows, self.cols, n, self.value_bits,
                                                         self.policy_init, **self.sram_options(sync_read=True))
        if self.dynamic:
            m.submodules.prng = prng = blk.prng()
            m.submodules.policy = pol = blk.policy(n)
            m.submodules.slip = slip = blk.slip(n)
        coords, start_coords = [], []    # the move by each action code, from the position / the start
        for code in range(n):
            coords.append(blk.coord_unit(self.rows, self.cols, n))
            start_coords.append(blk.coord_unit(self.rows, self.cols, n))
            m.submodules[f"coord_{code}"] = coords[-1]
            m.submodules[f"coord_start_{code}"] = start_coords[-1]
        m.submodules.step_counter = sc = blk.step_counter(self.step_bits)
        m.submodules.episode_counter = ec = blk.episode_counter(self.episode_bits)
        m.submodules.cmp_obstacle = cmp_o = blk.cmp_obstacle(TILE_BITS)
        m.submodules.cmp_goal = cmp_e = blk.cmp_goal(TILE_BITS)
        m.submodules.cmp_step_limit = cmp_lim = blk.cmp_step_limit(self.step_bits)
        m.submodules.cmp_last_episode = cmp_last = blk.cmp_last_episode(self.episode_bits)

        # --- registers ---------------------------------------------------------------------------
        a = Signal(mm.row_bits)          # position after the previous step (stage 2)
        b = Signal(mm.col_bits)
        running = Signal()
        started = Signal()
        wr_ignored = Signal()
        cfg_episodes = Signal(self.episode_bits)
        cfg_max_steps = Signal(self.step_bits)
        cfg_start_a = Signal(mm.row_bits)
        cfg_start_b = Signal(mm.col_bits)
        cfg_epsilon = Signal(EPSILON_BITS)
        cfg_slippery = Signal()
        prime = Signal(2)                # 1: the SRAMs read the start cell; 2: its word is there
        fresh = Signal()                 # the current step is the run's first: no previous step
        at_limit = Signal()              # the previous step's number == max_steps
        last_episode = Signal()          # the previous step's episode is the run's last
        start_action = Signal(abits)     # the policy action of the start cell
        start_targets = [Signal(mm.addr_bits, name=f"start_target_{c}") for c in range(n)]
        # The next step's draw, decoded (from the PRNG register, two draws ahead of the step):
        explore_1 = Signal()
        rand_1 = Signal(abits)
        k_1 = Signal(2)
        # The current step's draw, decoded, and what follows from it alone:
        explore = Signal()
        k_eff = Signal(2)                # the slip draw, 0 when not slippery
        slipped_rand = Signal(abits)     # the executed action if exploring
        exec_start = Signal(abits)       # the executed action of a step from the start
        start_next = Signal(mm.addr_bits)  # the position after a step from the start
        prev_action = Signal(abits)      # executed action of the previous step (trace)

        results = self.results
        busy = Signal()
        m.d.comb += busy.eq(running | (prime != 0) | results.valid)
        accept = Signal()
        m.d.comb += accept.eq(self.start & ~busy)

        # --- stage 2: the previous step's tile decides ----------------------------------------------
        tile = env.rd.data
        m.d.comb += [cmp_o.a.eq(tile), cmp_o.b.eq(int(Tile.O)), cmp_e.a.eq(tile), cmp_e.b.eq(int(Tile.E))]
        ends = Signal()                  # the previous step ends its episode
        m.d.comb += ends.eq(~fresh & (cmp_o.eq | cmp_e.eq | at_limit))
        stall = Signal()                 # its record cannot be stored yet
        m.d.comb += stall.eq(ends & results.valid & ~results.ready)
        check = Signal()                 # the previous step completes this cycle
        m.d.comb += check.eq(running & ~fresh & ~stall)
        take = Signal()                  # the current step is taken this cycle
        m.d.comb += take.eq(running & ~stall & ~(ends & last_episode))

        # --- stage 1: the current step, from the position or from the start ------------------------
        # Every action's target from the position is ready before the policy word is (one
        # CoordUnit per action code); the policy action, slipped, only selects among them. A step
        # from the start has its next position ready in a register (start_next).
        pol_action = act.action
        exec_pos = Signal(abits)
        if self.dynamic:
            slipped_pol = Signal(abits)
            drive_slipped_action(m, self.actions, pol_action, k_eff, 1, slipped_pol)
            m.d.comb += exec_pos.eq(Mux(explore, slipped_rand, slipped_pol))
        else:
            m.d.comb += exec_pos.eq(pol_action)
        from_pos = Signal(mm.addr_bits)  # (a << col_bits) | b after a step from the position
        target = 0                       # a Mux chain, not a Switch: see drive_slipped_action
        for code, cu in enumerate(coords):
            m.d.comb += [cu.a.eq(a), cu.b.eq(b), cu.action.eq(code)]
            target = Mux(exec_pos == code, Cat(Mux(cu.bump, b, cu.tb), Mux(cu.bump, a, cu.ta)), target)
        m.d.comb += from_pos.eq(target)
        nxt = Signal(mm.addr_bits)       # the next position: the SRAMs' read address
        m.d.comb += nxt.eq(Mux(ends | (prime == 1), start_next, from_pos))   # the reset mux
        executed = Mux(ends, exec_start, exec_pos)
        for sram in (env, act):
            m.d.comb += [sram.rd.addr.eq(nxt), sram.rd.en.eq((prime == 1) | take)]

        # --- the draws, decoded ahead ---------------------------------------------------------------
        load_0 = Signal()                # the current step's decoded draw is loaded
        m.d.comb += load_0.eq((prime == 2) | take)
        if self.dynamic:
            m.d.comb += [pol.r.eq(prng.state), pol.epsilon.eq(cfg_epsilon), pol.policy_action.eq(0),
                         slip.r.eq(prng.state), slip.enable.eq(1), slip.action_in.eq(0),
                         prng.seed.eq(self.seed), prng.load.eq(accept),
                         prng.advance.eq((prime != 0) | take)]
            with m.If((prime != 0) | take):
                m.d.sync += [explore_1.eq(pol.explore), rand_1.eq(prng.state[16:16 + abits]), k_1.eq(slip.k)]
            k_next = Mux(cfg_slippery, k_1, 0)
            rand_next = Signal(abits)
            pol_next = Signal(abits)
            drive_slipped_action(m, self.actions, rand_1, k_next, 1, rand_next)
            drive_slipped_action(m, self.actions, start_action, k_next, 1, pol_next)
            exec_start_next = Mux(explore_1, rand_next, pol_next)
            with m.If(load_0):
                m.d.sync += [explore.eq(explore_1), k_eff.eq(k_next), slipped_rand.eq(rand_next)]
        else:
            exec_start_next = start_action
        with m.If(load_0):
            m.d.sync += exec_start.eq(exec_start_next)
            with m.Switch(exec_start_next):
                for code, target in enumerate(start_targets):
                    with m.Case(code):
                        m.d.sync += start_next.eq(target)

        # --- counters and their flags, one step ahead -------------------------------------------------
        m.d.comb += [
            sc.clr.eq(accept | (take & (ends | fresh))),
            sc.inc.eq(take),
            ec.clr.eq(accept),
            ec.inc.eq(check & ends),
            cmp_lim.a.eq(sc.count + 2), cmp_lim.b.eq(cfg_max_steps),
            cmp_last.a.eq(ec.count + 2), cmp_last.b.eq(cfg_episodes),
        ]
        for code, cu in enumerate(start_coords):
            m.d.comb += [cu.a.eq(cfg_start_a), cu.b.eq(cfg_start_b), cu.action.eq(code)]
        with m.If(accept):
            m.d.sync += [
                prime.eq(1), started.eq(1),
                a.eq(self.start_a), b.eq(self.start_b), start_next.eq(Cat(self.start_b, self.start_a)),
                cfg_episodes.eq(self.episodes), cfg_max_steps.eq(self.max_steps),
                cfg_start_a.eq(self.start_a), cfg_start_b.eq(self.start_b),
                cfg_epsilon.eq(self.epsilon), cfg_slippery.eq(self.slippery),
                last_episode.eq(self.episodes == 1),
            ]
        with m.Elif(prime == 1):
            m.d.sync += prime.eq(2)
            for target, cu in zip(start_targets, start_coords):
                m.d.sync += target.eq(Cat(Mux(cu.bump, cfg_start_b, cu.tb), Mux(cu.bump, cfg_start_a, cu.ta)))
        with m.Elif(prime == 2):
            m.d.sync += [prime.eq(0), running.eq(1), fresh.eq(1), start_action.eq(pol_action)]
        with m.Elif(running):
            with m.If(take):
                m.d.sync += [a.eq(nxt[mm.col_bits:]), b.eq(nxt[:mm.col_bits]), fresh.eq(0),
                             prev_action.eq(executed),
                             at_limit.eq(Mux(ends | fresh, cfg_max_steps == 1, cmp_lim.eq))]
            with m.If(check & ends):
                m.d.sync += last_episode.eq(cmp_last.eq)
                with m.If(last_episode):
                    m.d.sync += running.eq(0)

        mark = None
        if self.ecc != "none":          # docs/spec.md section 10.2: the words each step uses
            start_flags = [Signal(name="start_corrected"), Signal(name="start_uncorrectable")]
            with m.If(prime == 2):       # the start cell's word, latched for every step from the start
                m.d.sync += [start_flags[0].eq(act.ecc_corrected), start_flags[1].eq(act.ecc_uncorrectable)]
            uses = [check, take & ~ends, take & ends]   # stage 2, stage 1 from the position, from the start
            corrected = [u & f for u, f in zip(uses, (env.ecc_corrected, act.ecc_corrected, start_flags[0]))]
            bad = [u & f for u, f in zip(uses, (env.ecc_uncorrectable, act.ecc_uncorrectable, start_flags[1]))]
            drive_ecc_status(m, self, accept, corrected, bad, registered=True)
            mark = drive_episode_mark(m, accept, bad[0] | bad[1], check & ends, bad[2])
        drive_record_register(m, results, check & ends, ec.count, tile, sc.next, cmp_e.eq, mark)
        drive_write_ports_and_status(m, self, env, act, busy, started, wr_ignored, accept)
        if self.has_trace:
            tr = self.trace
            m.d.comb += [tr.valid.eq(check), tr.episode.eq(ec.count), tr.step.eq(sc.next),
                         tr.a.eq(a), tr.b.eq(b), tr.action.eq(prev_action), tr.tile.eq(tile)]
            # the chosen action (before the slip), for the trace only: registers synthesis never sees
            prev_chosen = Signal(abits)
            chosen = executed
            if self.dynamic:
                rand_0 = Signal(abits)           # the current step's random action, unslipped
                chosen_start = Signal(abits)     # the chosen action of a step from the start
                with m.If(load_0):
                    m.d.sync += [rand_0.eq(rand_1), chosen_start.eq(Mux(explore_1, rand_1, start_action))]
                chosen = Mux(ends, chosen_start, Mux(explore, rand_0, pol_action))
            with m.If(running & take):
                m.d.sync += prev_chosen.eq(chosen)
            m.d.comb += tr.chosen.eq(prev_chosen)

        # --- verification hook ----------------------------------------------------------------------------
        self.registers = {
            "a": a, "b": b, "running": running, "started": started, "wr_ignored": wr_ignored,
            "cfg_episodes": cfg_episodes, "cfg_max_steps": cfg_max_steps,
            "cfg_start_a": cfg_start_a, "cfg_start_b": cfg_start_b,
            "cfg_epsilon": cfg_epsilon, "cfg_slippery": cfg_slippery,
            "prime": prime, "fresh": fresh, "at_limit": at_limit, "last_episode": last_episode,
            "start_action": start_action,
        }
        self.instances = {
            "env_sram": env, "action_sram": act, "step_counter": sc, "episode_counter": ec,
            "cmp_obstacle": cmp_o, "cmp_goal": cmp_e, "cmp_step_limit": cmp_lim, "cmp_last_episode": cmp_last,
            **{f"coord_{code}": cu for code, cu in enumerate(coords)},
            **{f"coord_start_{code}": cu for code, cu in enumerate(start_coords)},
        }
        if self.dynamic:
            self.instances.update(prng=prng, policy=pol, slip=slip)
        return m
