"""QLearner: Q-learning and SARSA on the chip, one exact update per clock cycle (docs/spec.md section 9)."""

from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal, signed
from amaranth.lib import data, memory, stream, wiring
from amaranth.lib.wiring import In, Out

from qaccel import ecc as code
from qaccel import record
from qaccel.actions import action_set
from qaccel.learnconfig import FRACTION_BITS
from qaccel.memmap import MemMap
from qaccel.prng import EPSILON_BITS
from qaccel.runconfig import DEFAULT_COUNTER_BITS
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS, Tile

from gateware.ecc.status import drive_ecc_status, drive_episode_mark, ecc_status_members
from gateware.blocks.record_register import drive_record_register
from gateware.learn.blocks import REGISTERS, LearnerBlocks  # noqa: F401  (REGISTERS: re-exported)
from gateware.learn.lanes import MKind, UpdateLanes
from gateware.learn.starts import WallsAndStarts


def learn_trace_signature(rows, cols, n_actions, q_bits, episode_bits, step_bits):
    """The per-cycle debug outputs of :class:`QLearner` (all ``Out``)."""
    mm = MemMap(rows, cols)
    abits = action_set(n_actions).bits
    return wiring.Signature({
        "valid": Out(1), "episode": Out(episode_bits), "step": Out(step_bits),
        "a": Out(mm.row_bits), "b": Out(mm.col_bits),
        "chosen": Out(abits), "executed": Out(abits), "tile": Out(TILE_BITS),
        "bubble": Out(1),
        "a_valid": Out(1), "a_addr": Out(mm.addr_bits), "a_entry": Out(abits), "a_value": Out(signed(q_bits)),
        "b_valid": Out(1), "b_addr": Out(mm.addr_bits), "b_entry": Out(abits), "b_value": Out(signed(q_bits)),
    })


class QLearner(UpdateLanes, WallsAndStarts, wiring.Component):
    """Learns a Q-table on the grid in the environment SRAM (``mode`` 0), or runs the
    policy it learned (``mode`` 1, docs/spec.md sections 4 and 7), one step per clock cycle.

    A learning run is the fixed-point Q-learning or SARSA of docs/spec.md section 9,
    bit for bit: one step and one update per cycle. The update of a step needs
    the next state's row, which the next cycle reads anyway, so most updates
    are applied one cycle late by the *late lane* (its inputs held in a small
    register set, ``L``), with the bootstrap value m taken from that cycle's
    row read. Where the next row is the same row -- a bump into a wall, s' = s
    -- the next choice must see the update at once, so the *now lane* applies
    it in the same cycle, with m the maximum of the row already in hand: the
    hazard of every wall bump is resolved by this forwarding, never by a stall.
    Terminal updates (m = 0) also take the now lane. The two lanes write
    different entries through the Q memory's two write ports. One cycle
    without a step (a *bubble*) is spent only where docs/spec.md section 9.6 says:
    a step-limit cut whose landing row is not the start row, or that ends the
    run's last episode (the bootstrap row must be read), and two SARSA cases where the episode's last update
    depends on the one applied in the same cycle. After the last episode the
    policy memory is written from the final table, one row per cycle.

    Parameters
    ----------
    rows, cols : int
        Grid size, 1..256 each; addresses ``(a << col_bits) | b``.
    n_actions : int
        4 or 8.
    q_bits : int
        W, the width of a Q value (2..32); policy words are A + W bits (V = W).
    episode_bits, step_bits : int
        Counter widths (default 8).
    env_init : list of int, optional
        Initial environment SRAM (tile codes in address order).
    q_init : list of list of int, optional
        Initial Q rows in address order (default all zero).
    trace : bool
        Include the ``trace`` debug outputs.
    hyper : (int, int), optional
        ``(alpha_q, gamma_q)`` as elaboration-time constants of both update
        lanes (a design per pair; the multipliers fold into adders). The
        ``alpha`` and ``gamma`` inputs are then ignored; a run must use these
        values. Default: run-time inputs (one design for every run).
    blocks : LearnerBlocks, optional
        A verification hook: the factories of the blocks (default the real ones).
        After ``elaborate``, ``registers`` maps each name of :data:`REGISTERS`
        (and ``cfg_<input>`` for every latched configuration input) to its
        signal, and ``instances`` maps submodule names to the blocks built.
    ecc : str
        The code of the environment SRAM, the Q memory (per entry) and the policy memory
        (docs/spec.md section 10): ``"none"`` (default, the design unchanged), ``"parity"`` or
        ``"secded"``; the memory factories then get ``ecc=`` as a keyword, and the learner has the
        ``ecc_*`` outputs and the ``ecc_error`` record field of :class:`~gateware.tops.thesis.QAccelerator`.
        Uses counted: the environment word of every step, the Q row of every learning step,
        bubble and write-back cycle, the policy word of every step in mode 1.
    walls : bool
        A map with walls (docs/spec.md section 11.1): the environment SRAM is 3 bits wide, a move
        whose target holds ``W`` is blocked like an edge bump (the agent stays, s' = s, the tile is
        the one under the agent, kept in a register). Default False: the design unchanged.
    wall_reward : bool
        An input ``r_wall``: the reward of every blocked move (a wall or the grid's edge), R_W of
        section 11.1. Default False: a blocked move earns R_T, the design unchanged.
    random_starts : bool
        Exploring starts (section 11.2) with the input ``random_starts``: see Timing. (The
        attribute is ``exploring_starts``; ``random_starts`` is the port.)
    random_ties : bool
        A step that does not explore takes the j-th maximal action
        (:class:`~gateware.learn.tie_break.TieBreak`, section 11.3) in learning (mode 0); mode 1 and
        the policy write-back keep the lowest code.

    Members
    -------
    mode : ``In(1)``
        0 learn, 1 run the policy memory's policy (as :class:`QAccelerator`).
    sarsa : ``In(1)``
        0 Q-learning, 1 SARSA.
    episodes, max_steps, start_a, start_b, seed, slippery :
        As for :class:`~gateware.tops.thesis.QAccelerator`.
    alpha, gamma, eps0, eps_min, decay : ``In(16)``
        alpha_q, gamma_q, e0, e_min, decay_q. In ``mode`` 1, ``eps0`` is the
        fixed epsilon threshold of the run.
    r_step, r_obstacle, r_goal : ``In(W)``
        R_T, R_O, R_E in two's complement (unsigned ports: OpenSTA's
        Verilog reader refuses signed ones).
    r_wall : ``In(W)``, only with ``wall_reward``
        R_W, in two's complement.
    random_starts : ``In(1)``, only with ``random_starts``
        1: every episode begins at a drawn free cell; ``start_a``/``start_b`` are then the fallback
        cell (the first free cell in state order).
    start : ``In(1)``
        Pulse: starts a run; every configuration input is latched at that
        edge. Ignored while ``busy``.
    busy, done, wr_ignored : ``Out(1)``
        As for :class:`~gateware.tops.thesis.QAccelerator` (``wr_ignored``: a host write
        to the environment or Q memory arrived while busy and was dropped).
    saturated : ``Out(1)``
        Sticky: an update of the last run clamped. Cleared by ``start``.
    env_wr : ``Out(memory.WritePort.Signature(addr_width, shape=2))`` (``shape=3`` with ``walls``)
        Host write port of the environment SRAM (dropped while busy).
    q_wr : ``Out(memory.WritePort.Signature(addr_width, shape=ArrayLayout(signed(W), n)))``
        Host write port of the Q memory, whole rows (dropped while busy):
        loads an initial table, or zeroes it.
    q_rd : ``Out(memory.ReadPort.Signature(...))``
        Host read-back of a Q row, combinational; meaningful while idle.
    policy_rd : ``Out(memory.ReadPort.Signature(addr_width, shape=A + W))``
        Host read-back of the policy memory, combinational; meaningful while idle.
    results : ``Out(stream.Signature(record.layout(episode_bits, step_bits)))``
        One record per episode, as :class:`~gateware.tops.thesis.QAccelerator`'s.
    trace : ``Out(learn_trace_signature(...))``
        Per cycle: the step (``valid`` ... ``tile``, as the inference trace
        plus the ``chosen`` action), ``bubble``, and the two lanes' writes.

    Timing
    ------
    Cycle 0 has ``start`` = 1. Steps (and bubbles) take consecutive cycles
    from cycle 1; a step that would end an episode waits while the result
    register is full and not taken. In ``mode`` 0 the policy write-back then
    takes ``depth`` cycles, so with an always-ready consumer ``done`` is first
    1 in cycle steps + bubbles + depth + 1; in ``mode`` 1 in cycle steps + 2.
    The Q and policy memories keep their contents across runs and resets, so a
    new run continues from the current table (the host rewrites it through
    ``q_wr`` to start afresh).

    With ``random_starts`` = 1 every episode begins with its draws (docs/spec.md section 11.2), one
    cycle each, 1 to 16 per episode: the PRNG advances, :class:`~gateware.blocks.start_draw.StartDraw`
    names a cell, the environment is read there, and a free cell (or, at the 16th draw, the
    fallback) becomes the position. An update the episode's last step left in L is applied in its
    first draw (the Q row it needs is read there), so only the run's last episode can end in a
    bubble, and ``cycles`` = steps + draws + bubbles + depth + 1 (steps + draws + 2 in mode 1).
    With ``walls`` the tile of the start cell is read while idle and latched at ``start``.
    """

    def __init__(self, rows, cols, n_actions, q_bits, *, episode_bits=DEFAULT_COUNTER_BITS,
                 step_bits=DEFAULT_COUNTER_BITS, env_init=None, q_init=None, trace=True, hyper=None,
                 blocks=None, ecc="none", walls=False, wall_reward=False, random_starts=False, random_ties=False):
        if not (1 <= rows <= 256 and 1 <= cols <= 256):
            raise ValueError(f"QLearner: grid {rows}x{cols}; expected 1..256 rows and columns")
        for name, w in (("episode_bits", episode_bits), ("step_bits", step_bits)):
            if not isinstance(w, int) or not 1 <= w <= 32:
                raise ValueError(f"QLearner {name}: expected 1..32, got {w!r}")
        if not isinstance(q_bits, int) or not 2 <= q_bits <= 32:
            raise ValueError(f"QLearner q_bits: expected 2..32, got {q_bits!r}")
        self.rows, self.cols = rows, cols
        self.memmap = mm = MemMap(rows, cols)
        self.actions = action_set(n_actions)
        self.n_actions, self.q_bits = n_actions, q_bits
        self.episode_bits, self.step_bits = episode_bits, step_bits
        self.env_init = env_init
        self.q_init = q_init
        self.has_trace = bool(trace)
        self.hyper = None if hyper is None else tuple(int(v) for v in hyper)
        self.ecc = code.check_mode(ecc)
        self.walls, self.wall_reward = bool(walls), bool(wall_reward)
        self.exploring_starts, self.random_ties = bool(random_starts), bool(random_ties)  # (random_starts: the port)
        self.tile_bits = WALL_TILE_BITS if self.walls else TILE_BITS
        if blocks is not None and not isinstance(blocks, LearnerBlocks):
            raise TypeError(f"QLearner blocks: expected a LearnerBlocks, got {type(blocks).__name__}")
        self.blocks = blocks or LearnerBlocks()
        self.registers = None
        self.instances = None
        self.record_layout = record.layout(episode_bits, step_bits, ecc=self.ecc != "none")
        self.row_layout = data.ArrayLayout(signed(q_bits), n_actions)
        self.word_bits = self.actions.bits + q_bits
        ab = mm.addr_bits
        members = {
            "mode": In(1), "sarsa": In(1),
            "episodes": In(episode_bits), "max_steps": In(step_bits),
            "start_a": In(mm.row_bits), "start_b": In(mm.col_bits),
            "alpha": In(FRACTION_BITS), "gamma": In(FRACTION_BITS),
            "eps0": In(EPSILON_BITS), "eps_min": In(EPSILON_BITS), "decay": In(FRACTION_BITS),
            # two's complement, declared unsigned: OpenSTA's Verilog reader refuses signed ports
            "r_step": In(q_bits), "r_obstacle": In(q_bits), "r_goal": In(q_bits),
            "seed": In(32), "slippery": In(1), "start": In(1),
            "busy": Out(1), "done": Out(1), "wr_ignored": Out(1), "saturated": Out(1),
            "env_wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.tile_bits)),
            "q_wr": Out(memory.WritePort.Signature(addr_width=ab, shape=self.row_layout)),
            "q_rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.row_layout)),
            "policy_rd": Out(memory.ReadPort.Signature(addr_width=ab, shape=self.word_bits)),
            "results": Out(stream.Signature(self.record_layout)),
            **ecc_status_members(self.ecc),
        }
        if self.wall_reward:
            members["r_wall"] = In(q_bits)
        if self.exploring_starts:
            members["random_starts"] = In(1)
        if self.has_trace:
            members["trace"] = Out(learn_trace_signature(rows, cols, n_actions, q_bits, episode_bits, step_bits))
        super().__init__(members)

    def elaborate(self, platform):
        m = Module()
        e = self._blocks(m)
        self._registers(m, e)
        self._row_and_choice(m, e)
        self._move_and_tile(m, e)
        self._late_lane(m, e)
        self._now_lane(m, e)
        self._q_writes(m, e)
        self._control(m, e)
        self._policy_write_back(m, e)
        self._results(m, e)
        self._outputs(m, e)
        return m

    # --- sub-blocks of elaborate, in the order of their statements; ``e`` their signals ---------

    def _blocks(self, m):
        """The blocks, built with the factories of ``blocks``; the namespace ``e`` holding them."""
        mm, w, n = self.memmap, self.q_bits, self.n_actions
        k = self.blocks
        code_kw = {} if self.ecc == "none" else {"ecc": self.ecc}
        wall_kw = {"tile_bits": WALL_TILE_BITS} if self.walls else {}
        inst = {
            "env_sram": k.env_sram(self.rows, self.cols, self.env_init, **code_kw, **wall_kw),
            "q_memory": k.q_memory(self.rows, self.cols, n, w, self.q_init, **code_kw),
            "policy_sram": k.policy_sram(self.rows, self.cols, n, w, **code_kw),
            "row_argmax": k.row_argmax(n, w),
            "late_update": k.late_update(w, *(self.hyper or ())),
            "now_update": k.now_update(w, *(self.hyper or ())),
            "epsilon_schedule": k.epsilon_schedule(),
            "prng": k.prng(),
            "policy": k.policy(n),
            "slip": k.slip(n),
            "coord_unit": k.coord_unit(self.rows, self.cols, n),
            "step_counter": k.step_counter(self.step_bits),
            "episode_counter": k.episode_counter(self.episode_bits),
            "cmp_obstacle": k.cmp_obstacle(TILE_BITS),
            "cmp_goal": k.cmp_goal(TILE_BITS),
            "cmp_step_limit": k.cmp_step_limit(self.step_bits),
            "cmp_last_episode": k.cmp_last_episode(self.episode_bits),
        }
        if self.random_ties:
            inst["tie_break"] = k.tie_break(n, w)
        if self.exploring_starts:
            inst["start_draw"] = k.start_draw(self.rows, self.cols)
        for name, block in inst.items():
            m.submodules[name] = block
        self.instances = inst
        e = SimpleNamespace(mm=mm, w=w, n=n, abits=self.actions.bits)
        e.env, e.qmem, e.pol, e.rmax = inst["env_sram"], inst["q_memory"], inst["policy_sram"], inst["row_argmax"]
        e.upd_a, e.upd_b, e.eps, e.prng = (inst["late_update"], inst["now_update"], inst["epsilon_schedule"],
                                           inst["prng"])
        e.egreedy, e.slip, e.cu = inst["policy"], inst["slip"], inst["coord_unit"]
        e.sc, e.ec = inst["step_counter"], inst["episode_counter"]
        e.cmp_o, e.cmp_e, e.cmp_lim, e.cmp_last = (inst["cmp_obstacle"], inst["cmp_goal"], inst["cmp_step_limit"],
                                                   inst["cmp_last_episode"])
        e.tie, e.sd = inst.get("tie_break"), inst.get("start_draw")
        return e

    def _registers(self, m, e):
        """The registers (the ``registers`` hook), ``busy`` and ``accept``."""
        mm, w, abits = e.mm, e.w, e.abits
        a = Signal(mm.row_bits)
        b = Signal(mm.col_bits)
        running = Signal()               # steps (and bubbles) are being taken
        sweeping = Signal()              # the policy memory is being written from the table
        sweep_addr = Signal(mm.addr_bits)
        started = Signal()
        wr_ignored = Signal()
        saturated = Signal()
        bubble = Signal()                # this cycle applies L without a step
        last_done = Signal()             # the last episode has ended (a bubble may follow)
        cfg = {name: Signal.like(getattr(self, name), name=f"cfg_{name}") for name in (
            "mode", "sarsa", "episodes", "max_steps", "start_a", "start_b", "alpha", "gamma",
            "eps_min", "decay", "r_step", "r_obstacle", "r_goal", "slippery")}
        # L: the update the late lane applies (in the next stepping cycle, or in a bubble)
        l_valid = Signal()
        l_addr = Signal(mm.addr_bits)
        l_entry = Signal(abits)
        l_q = Signal(signed(w))          # the entry's value before the update (forwarded when it was made)
        l_rho = Signal(signed(w))
        l_kind = Signal(MKind)
        l_mrow = Signal(mm.addr_bits)    # the row a bubble reads for m

        self.registers = {"a": a, "b": b, "running": running, "sweeping": sweeping, "sweep_addr": sweep_addr,
                          "started": started, "saturated": saturated, "bubble": bubble, "last_done": last_done,
                          "l_valid": l_valid, "l_addr": l_addr, "l_entry": l_entry, "l_q": l_q, "l_rho": l_rho,
                          "l_kind": l_kind, "l_mrow": l_mrow,
                          **{f"cfg_{name}": sig for name, sig in cfg.items()}}
        self._map_registers(cfg)
        vars(e).update({name: sig for name, sig in self.registers.items() if not name.startswith("cfg_")})
        e.wr_ignored, e.cfg = wr_ignored, cfg

        busy = Signal()
        m.d.comb += busy.eq(running | sweeping | self.results.valid)
        accept = Signal()
        m.d.comb += accept.eq(self.start & ~busy)
        e.busy, e.accept, e.learn, e.sarsa = busy, accept, ~cfg["mode"], cfg["sarsa"]

    def _row_and_choice(self, m, e):
        """The Q row read (the sweep's, a bubble's, the step's or the host's), the policy read,
        the chosen and the executed action."""
        mm, qmem, pol, rmax, running = e.mm, e.qmem, e.pol, e.rmax, e.running
        s = Signal(mm.addr_bits)
        m.d.comb += s.eq(Cat(e.b, e.a))
        with m.If(e.sweeping):
            m.d.comb += qmem.rd.addr.eq(e.sweep_addr)
        with m.Elif(running & (e.bubble | e.drawing if self.exploring_starts else e.bubble)):
            m.d.comb += qmem.rd.addr.eq(e.l_mrow)
        with m.Elif(running):
            m.d.comb += qmem.rd.addr.eq(s)
        with m.Else():
            m.d.comb += qmem.rd.addr.eq(self.q_rd.addr)
        row = qmem.rd.data
        m.d.comb += [rmax.row.eq(row), self.q_rd.data.eq(row)]
        m.d.comb += [pol.rd.addr.eq(Mux(running, s, self.policy_rd.addr)), self.policy_rd.data.eq(pol.rd.data)]

        egreedy, slip = e.egreedy, e.slip
        greedy = rmax.argmax
        if self.random_ties:             # docs/spec.md section 11.3, learning only
            m.d.comb += [e.tie.row.eq(row), e.tie.r.eq(e.prng.next)]
            greedy = e.tie.choice
        m.d.comb += [
            egreedy.r.eq(e.prng.next), egreedy.epsilon.eq(e.eps.e),
            egreedy.policy_action.eq(Mux(e.learn, greedy, pol.action)),
            slip.r.eq(e.prng.next), slip.enable.eq(e.cfg["slippery"]), slip.action_in.eq(egreedy.action),
        ]
        e.s, e.row = s, row
        e.c = egreedy.action             # the chosen action: its entry is updated
        e.x = slip.action                # the executed action

    def _move_and_tile(self, m, e):
        """The move, the state landed on and its tile; the end-of-episode tests, the reward;
        whether this cycle takes a step or a bubble."""
        mm, w, cu, cfg, a, b = e.mm, e.w, e.cu, e.cfg, e.a, e.b
        cmp_o, cmp_e, cmp_lim, cmp_last = e.cmp_o, e.cmp_e, e.cmp_lim, e.cmp_last
        m.d.comb += [cu.a.eq(a), cu.b.eq(b), cu.action.eq(e.x)]
        blocked = self._blocked(m, e)    # cu.bump, or also a wall with ``walls``
        na = Signal(mm.row_bits)
        nb = Signal(mm.col_bits)
        m.d.comb += [na.eq(Mux(blocked, a, cu.ta)), nb.eq(Mux(blocked, b, cu.tb))]
        s2 = Signal(mm.addr_bits)        # the state landed on
        m.d.comb += s2.eq(Cat(nb, na))
        tile = self._env_read(m, e, s2, blocked)  # the tile under the agent after the move
        m.d.comb += [
            cmp_o.a.eq(tile), cmp_o.b.eq(int(Tile.O)),
            cmp_e.a.eq(tile), cmp_e.b.eq(int(Tile.E)),
            cmp_lim.a.eq(e.sc.next), cmp_lim.b.eq(cfg["max_steps"]),
            cmp_last.a.eq(e.ec.next), cmp_last.b.eq(cfg["episodes"]),
        ]
        terminal = Signal()
        ends = Signal()
        cut = Signal()
        m.d.comb += [terminal.eq(cmp_o.eq | cmp_e.eq), ends.eq(terminal | cmp_lim.eq), cut.eq(cmp_lim.eq & ~terminal)]
        rho = Signal(signed(w))
        by_tile = Mux(cmp_e.eq, cfg["r_goal"], Mux(cmp_o.eq, cfg["r_obstacle"], cfg["r_step"]))
        m.d.comb += rho.eq((Mux(blocked, cfg["r_wall"], by_tile) if self.wall_reward else by_tile).as_signed())
        start_addr = Signal(mm.addr_bits)
        m.d.comb += start_addr.eq(Cat(cfg["start_b"], cfg["start_a"]))
        row_c = Signal(signed(w))        # Q[s][c] as read
        m.d.comb += row_c.eq(e.row[e.c])

        slot = Signal()                  # a cycle that would take a step
        step = Signal()                  # a step is taken
        bub = Signal()                   # a bubble is taken
        stepping = e.running & ~e.bubble
        if self.exploring_starts:
            stepping = stepping & ~e.drawing
        m.d.comb += [
            slot.eq(stepping),
            step.eq(slot & (~ends | ~self.results.valid | self.results.ready)),
            bub.eq(e.running & e.bubble),
        ]
        e.na, e.nb, e.s2, e.tile, e.terminal, e.ends, e.cut, e.rho = na, nb, s2, tile, terminal, ends, cut, rho
        e.blocked = blocked
        e.start_addr, e.row_c, e.step, e.bub = start_addr, row_c, step, bub

    def _control(self, m, e):
        """The counters, the PRNG and the schedule; the start, a step, a bubble, a draw."""
        accept, step, ends, learn, cfg = e.accept, e.step, e.ends, e.learn, e.cfg
        eps, sc, ec = e.eps, e.sc, e.ec
        m.d.comb += [
            e.prng.seed.eq(self.seed), e.prng.load.eq(accept),
            e.prng.advance.eq(step | e.draw if self.exploring_starts else step),
            sc.clr.eq(accept | (step & ends)), sc.inc.eq(step),
            ec.clr.eq(accept), ec.inc.eq(step & ends),
            eps.e0.eq(self.eps0), eps.load.eq(accept), eps.decay.eq(learn & step & ends),
            eps.e_min.eq(Mux(accept, self.eps_min, cfg["eps_min"])),
            eps.decay_q.eq(Mux(accept, self.decay, cfg["decay"])),
        ]
        a, b, running, sweeping, sweep_addr = e.a, e.b, e.running, e.sweeping, e.sweep_addr
        with m.If(accept):
            m.d.sync += [running.eq(1), e.started.eq(1), e.wr_ignored.eq(0), e.saturated.eq(0),
                         e.bubble.eq(0), e.last_done.eq(0), e.l_valid.eq(0),
                         a.eq(self.start_a), b.eq(self.start_b)]
            m.d.sync += [sig.eq(getattr(self, name)) for name, sig in cfg.items()]
            self._map_start(m, e)
        with m.Elif(step):
            m.d.sync += [e.l_valid.eq(learn & e.defer), e.l_addr.eq(e.s), e.l_entry.eq(e.c), e.l_q.eq(e.q_c),
                         e.l_rho.eq(e.rho), e.l_kind.eq(e.kind), e.l_mrow.eq(e.mrow), e.bubble.eq(e.go_bubble)]
            with m.If(ends):
                m.d.sync += [a.eq(cfg["start_a"]), b.eq(cfg["start_b"])]
                self._map_episode_end(m, e)
                with m.If(e.cmp_last.eq):
                    m.d.sync += e.last_done.eq(1)
                    with m.If(~e.go_bubble):
                        m.d.sync += [running.eq(0), sweeping.eq(learn), sweep_addr.eq(0)]
            with m.Else():
                m.d.sync += [a.eq(e.na), b.eq(e.nb)]
                if self.walls:
                    m.d.sync += e.cur_tile.eq(e.tile)
        with m.Elif(e.bub):
            m.d.sync += [e.bubble.eq(0), e.l_valid.eq(0)]
            with m.If(e.last_done):
                m.d.sync += [running.eq(0), sweeping.eq(1), sweep_addr.eq(0)]
        if self.exploring_starts:
            with m.Elif(e.draw):
                self._draw(m, e)

    def _policy_write_back(self, m, e):
        """The policy write-back: after a learning run, (argmax, max) of every row in address order."""
        pol, rmax, sweeping, sweep_addr = e.pol, e.rmax, e.sweeping, e.sweep_addr
        m.d.comb += [pol.wr.addr.eq(sweep_addr), pol.wr.en.eq(sweeping),
                     pol.wr.data.eq(Cat(rmax.max, rmax.argmax))]   # (argmax << W) | max
        with m.If(sweeping):
            m.d.sync += sweep_addr.eq(sweep_addr + 1)
            with m.If(sweep_addr == e.mm.depth - 1):
                m.d.sync += sweeping.eq(0)

    def _results(self, m, e):
        """The record of every episode, with the ECC status when the memories have a code."""
        mark = None
        step, bub, learn, env, qmem, pol = e.step, e.bub, e.learn, e.env, e.qmem, e.pol
        if self.ecc != "none":          # docs/spec.md section 10.2
            uses = [step, (learn & (step | bub)) | e.sweeping, ~learn & step]
            if self.exploring_starts:   # a draw reads the environment, and the Q row when it applies L
                uses[:2] = [step | e.draw, uses[1] | (e.draw & e.a_fire)]
            flags = [(env.ecc_corrected, env.ecc_uncorrectable), (qmem.ecc_corrected, qmem.ecc_uncorrectable),
                     (pol.ecc_corrected, pol.ecc_uncorrectable)]
            bad = [u & f[1] for u, f in zip(uses, flags)]
            drive_ecc_status(m, self, e.accept, [u & f[0] for u, f in zip(uses, flags)], bad)
            mark = drive_episode_mark(m, e.accept, step & (bad[0] | bad[1] | bad[2]), step & e.ends)
        drive_record_register(m, self.results, step & e.ends, e.ec.count, e.tile, e.sc.next, e.cmp_e.eq, mark)

    def _outputs(self, m, e):
        """The host's environment writes, gated by busy; the status outputs; the trace."""
        env, busy = e.env, e.busy
        m.d.comb += [env.wr.addr.eq(self.env_wr.addr), env.wr.data.eq(self.env_wr.data),
                     env.wr.en.eq(self.env_wr.en & ~busy)]
        with m.If(busy & (self.env_wr.en | self.q_wr.en)):
            m.d.sync += e.wr_ignored.eq(1)

        m.d.comb += [self.busy.eq(busy), self.done.eq(e.started & ~busy), self.wr_ignored.eq(e.wr_ignored),
                     self.saturated.eq(e.saturated)]
        if self.has_trace:
            tr, upd_a, upd_b = self.trace, e.upd_a, e.upd_b
            m.d.comb += [
                tr.valid.eq(e.step), tr.episode.eq(e.ec.count), tr.step.eq(e.sc.next),
                tr.a.eq(e.na), tr.b.eq(e.nb), tr.chosen.eq(e.c), tr.executed.eq(e.x), tr.tile.eq(e.tile),
                tr.bubble.eq(e.bub),
                tr.a_valid.eq(e.a_fire), tr.a_addr.eq(e.l_addr), tr.a_entry.eq(e.l_entry), tr.a_value.eq(upd_a.new),
                tr.b_valid.eq(e.b_fire), tr.b_addr.eq(e.s), tr.b_entry.eq(e.c), tr.b_value.eq(upd_b.new),
            ]
