"""QAccelerator: the thesis Q-learning inference accelerator (section 3.5.1, Fig 3.13) as one Component."""

from types import SimpleNamespace

from amaranth.hdl import Cat, Module, Mux, Signal
from amaranth.lib import memory, stream, wiring
from amaranth.lib.wiring import In, Out

from qaccel import ecc as code
from qaccel import record
from qaccel.actions import action_set
from qaccel.memmap import MemMap
from qaccel.tiles import WALL_TILE_BITS, Tile

from gateware.ecc.status import drive_ecc_status, drive_episode_mark, ecc_status_members
from gateware.blocks.record_register import drive_record_register
from gateware.blocks.counters import DEFAULT_COUNTER_BITS
from gateware.blocks.env_sram import TILE_BITS
from gateware.blocks.epsilon_greedy import EPSILON_BITS
from gateware.tops import explore
from gateware.tops.shared import Blocks, drive_write_ports_and_status, record_layout, trace_signature

__all__ = ["REGISTERS", "Blocks", "QAccelerator", "drive_write_ports_and_status", "record_layout",
           "top_features", "trace_signature"]


#: The names of :attr:`QAccelerator.registers`, the top's own registers (walls and exploring starts
#: add :data:`gateware.tops.explore.WALL_REGISTERS` and ``START_REGISTERS``).
REGISTERS = ("a", "b", "running", "started", "wr_ignored", "cfg_episodes", "cfg_max_steps",
             "cfg_start_a", "cfg_start_b", "cfg_epsilon", "cfg_slippery")


def top_features(cls):
    """What the inference top class ``cls`` runs beyond docs/spec.md sections 4-10: the subset of
    ``{"walls", "random_starts"}`` it names in a ``FEATURES`` attribute **of its own class body**
    (not inherited: a subclass that draws its own datapath states its own)."""
    return frozenset(vars(cls).get("FEATURES", ()))


class QAccelerator(wiring.Component):
    """Runs the greedy policy stored in the policy SRAM on the grid stored in the
    environment SRAM, one step per clock cycle, and streams one docs/spec.md section 5
    record per episode.

    Parameters
    ----------
    rows, cols : int
        Grid size, 1..256 each. Coordinates are ``row_bits`` / ``col_bits``
        wide and both SRAMs ``MemMap(rows, cols).depth`` words deep
        (address ``(a << col_bits) | b``, :mod:`qaccel.memmap`).
    n_actions : int
        4 or 8; A = 2 or 3 action bits (:mod:`qaccel.actions`).
    value_bits : int
        V, the value field of a policy word (docs/spec.md section 6); words are A + V bits.
    episode_bits, step_bits : int
        Widths of the episode and step counters (default 8, as in the thesis).
        ``episodes`` must fit ``episode_bits`` and ``max_steps`` ``step_bits``
        (:meth:`qaccel.runconfig.RunConfig.make` checks and widens them).
    env_init, policy_init : list of int, optional
        Initial SRAM contents in address order (:attr:`qaccel.pack.Image.env`,
        :attr:`~qaccel.pack.Image.policy`); see :meth:`from_image`.
    trace : bool
        Include the ``trace`` debug outputs (default True).
    dynamic : bool
        Include the dynamic policy block and stochastic environment (PRNG,
        epsilon-greedy, slip; default True). With False the design is the
        thesis's static greedy architecture: ``epsilon``, ``seed`` and
        ``slippery`` are still ports but are ignored, and every run behaves
        as docs/spec.md section 4. Used to report what the dynamic blocks cost.
    blocks : Blocks, optional
        Verification hook: the factories of the thesis blocks (default
        ``Blocks()``, the real classes). The formal harness
        (:mod:`gateware.formal`) passes one with a deliberately broken block.
        With the default the design (and its Verilog) is the real accelerator.
    ecc : str
        The code of both SRAMs (docs/spec.md section 10): ``"none"`` (default: the design is
        exactly the thesis's), ``"parity"`` or ``"secded"``. With a code the SRAMs are built with
        ``ecc=`` (``blocks`` factories get it as a keyword) and the top has the status outputs
        below and the ``ecc_error`` record field.
    walls : bool
        A map with walls (docs/spec.md section 11.1, :mod:`gateware.tops.explore`): the environment
        SRAM and ``env_wr.data`` are 3 bits wide and a move onto ``W`` is blocked. Default False
        (the design of sections 4-10). :meth:`from_image` sets it from ``image.tile_bits``.
    random_starts : bool
        Exploring starts (docs/spec.md section 11.2, :mod:`gateware.tops.explore`): the input
        ``random_starts`` and a :class:`~gateware.blocks.start_draw.StartDraw`; the PRNG is built
        even with ``dynamic=False``. Default False.
    src_loc_at : int
        As for any Amaranth component: how many frames up the source location is.

    Members
    -------
    episodes : ``In(episode_bits)``
        Number of episodes of a run, >= 1.
    max_steps : ``In(step_bits)``
        Step limit of an episode, >= 1.
    start_a, start_b : ``In(row_bits)``, ``In(col_bits)``
        Start position (row, column) of every episode; must be inside the grid.
    epsilon : ``In(16)``
        Epsilon-greedy threshold (probability epsilon / 65536); 0 = greedy only.
    seed : ``In(32)``
        xorshift32 seed, non-zero.
    slippery : ``In(1)``
        Slippery dynamics on (docs/spec.md section 7).
    random_starts : ``In(1)``, only with ``random_starts=True``
        Exploring starts in this run: every episode begins at a drawn free cell, and
        ``start_a``/``start_b`` name the fallback cell (the first free cell in state order).
    start : ``In(1)``
        Pulse: starts a run. All configuration inputs are sampled (latched)
        at the clock edge where ``start`` is seen and may change afterwards.
        **Ignored while** ``busy``.
    busy : ``Out(1)``
        A run is in progress: set from the cycle after an accepted ``start``
        until the last record has been taken by the consumer.
    done : ``Out(1)``
        Level: a run has finished (every record taken) and no other has been
        started since. 0 after reset and while ``busy``.
    wr_ignored : ``Out(1)``
        Sticky status: a write to either SRAM was attempted while ``busy`` (and
        dropped). Cleared by the next accepted ``start``.
    env_wr : ``Out(memory.WritePort.Signature(addr_width, shape=2))`` (shape 3 with ``walls``)
        Write port of the environment SRAM: ``addr``, ``data`` and ``en`` are
        inputs (``WritePort.Signature`` is written from the memory's side, so
        ``Out`` keeps its members' directions).
    policy_wr : ``Out(memory.WritePort.Signature(addr_width, shape=A + V))``
        Write port of the policy SRAM. Both write ports store at the clock
        edge when ``en`` is set and ``busy`` is 0; while ``busy`` the write is
        dropped and ``wr_ignored`` set (the running policy and map never
        change under the agent's feet). A write in the cycle of an accepted
        ``start`` is stored and seen by the run's first step.
    results : ``Out(stream.Signature(record_layout(episode_bits, step_bits)))``
        One record per episode, in order: ``episode``, ``last_tile`` (Tile
        code), ``steps``, ``reward``. ``valid`` and ``payload`` are registers
        (they do not depend on ``ready``); a record is transferred in a cycle
        where ``valid`` and ``ready`` are both 1. The output holds one record:
        while it is full and ``ready`` is 0, a step that would end an episode
        is not taken (the accelerator waits, PRNG and counters included);
        steps that end no episode go on. Nothing is lost or repeated.
    trace : ``Out(trace_signature(...))``, only with ``trace=True``
        Per-step debug outputs, combinational. ``valid`` is 1 in each cycle
        in which a step is taken; then ``episode`` is the episode index,
        ``step`` the step number in the episode (1-based), ``a``/``b`` the
        position after the move (before any return to the start), ``action``
        the executed action (after epsilon-greedy and slip), ``tile`` the
        tile under the agent and ``chosen`` the action before the slip (the
        policy's, or epsilon-greedy's random one): the fields of
        :class:`sw.model.Step`. A slip is a step whose ``action`` differs from
        ``chosen``.
    ecc_error, ecc_corrected, ecc_detected : only with ``ecc`` other than ``"none"``
        ``Out(1)``, ``Out(16)``, ``Out(16)``: the sticky uncorrectable-error flag and the saturating
        counts of uses of corrected and uncorrectable words since the last accepted ``start``
        (docs/spec.md section 10.2; :mod:`gateware.ecc.status`). A use is the policy word at the
        position or the environment word at the landing cell, in a cycle a step is taken.

    Internals (verification hook)
    -----------------------------
    Set by each :meth:`elaborate` (None before), for white-box checks such as
    the formal harness's helper lemmas; they add nothing to the design.

    registers : dict of str -> Signal
        The top's own registers, keys :data:`REGISTERS`: the position ``a``,
        ``b``; ``running`` (steps are being taken); ``started`` (a run was
        accepted since reset); ``wr_ignored``; the configuration latched at
        the accepted start, ``cfg_episodes``, ``cfg_max_steps``,
        ``cfg_start_a``, ``cfg_start_b``, ``cfg_epsilon``, ``cfg_slippery``; with walls or
        exploring starts also those of :mod:`gateware.tops.explore`.
    instances : dict of str -> component
        The block instances by submodule name (the fields of :class:`Blocks`;
        ``prng``, ``policy``, ``slip`` only with ``dynamic=True``, ``prng`` and ``start_draw`` with
        ``random_starts=True``).

    Timing
    ------
    The whole step is combinational between registers: policy SRAM read at
    the position -> epsilon-greedy -> slip -> CoordUnit (ADD/SUB/BUF, bump)
    -> next-position mux -> environment SRAM read at it -> comparators
    (obstacle, goal, step limit, last episode) -> registers. Number the
    clock edges so that edge 0 samples ``start`` = 1. Then:

    * the first step is taken in the cycle after edge 0 and registered at
      edge 1 (latency start -> first step: 1 cycle);
    * consecutive steps, within an episode and across episode boundaries,
      take consecutive cycles (0 cycles between episodes: the step that ends
      an episode loads the start position and clears the step counter);
    * the record of an episode is ``valid`` from the cycle after its last
      step; a run of N steps in total, with a consumer that is always ready,
      has ``done`` = 1 after edge N + 1 (``busy`` 1 after edges 0..N):
      counting the cycle in which ``start`` is 1 as cycle 0, ``done`` is first
      1 in cycle N + 2 (the ``cycles`` of :mod:`qaccel.backends.amaranth.inference`);
    * with exploring starts in the run, each episode's draws (1 to 16, one a cycle) come before
      its first step, the first episode's from cycle 1: with N steps and D draws in all,
      ``done`` is first 1 in cycle N + D + 2. With walls the step is still one cycle (the
      environment read at the target decides the move);
    * each cycle in which the output is full, ``ready`` is 0 and the next step
      would end an episode adds one cycle. ``results.ready`` reaches the step
      enable combinationally (it gates the registers' enables only).

    Unchecked inputs (the callers check them: :class:`qaccel.runconfig.RunConfig`,
    :mod:`qaccel.maps`): ``episodes`` or ``max_steps`` 0 (the counters would
    wrap), a start outside the grid, a seed of 0 (the PRNG stays 0).
    After reset: idle, ``busy`` = ``done`` = ``wr_ignored`` = 0, PRNG state 1.
    The reset does not touch the SRAMs: they hold their init contents after
    power-up and whatever was last written through the write ports otherwise.
    A ``start`` in a cycle with ``rst`` = 1 is lost.
    """

    #: Width of the record's ``agent`` field (0: none; the two-agent top has 1).
    AGENT_BITS = 0
    #: The dataclass of block factories ``blocks`` takes (:class:`Blocks`; the two-agent top has its own).
    BLOCKS = Blocks
    #: docs/spec.md section 11 features this top runs (:func:`top_features`; a subclass states its own).
    FEATURES = frozenset({"walls", "random_starts"})

    def __init__(self, rows, cols, n_actions, value_bits, *,
                 episode_bits=DEFAULT_COUNTER_BITS, step_bits=DEFAULT_COUNTER_BITS,
                 env_init=None, policy_init=None, trace=True, dynamic=True, blocks=None,
                 ecc="none", walls=False, random_starts=False, src_loc_at=0):
        if not (1 <= rows <= 256 and 1 <= cols <= 256):
            raise ValueError(f"QAccelerator: grid {rows}x{cols}; expected 1..256 rows and columns")
        self.walls, self.has_random_starts = bool(walls), bool(random_starts)
        self.tile_bits = WALL_TILE_BITS if self.walls else TILE_BITS
        missing = {f for f, on in (("walls", walls), ("random_starts", random_starts)) if on} - top_features(type(self))
        if missing:
            raise ValueError(f"{type(self).__name__}: no {' or '.join(sorted(missing))} (docs/spec.md section 11)")
        for name, w in (("episode_bits", episode_bits), ("step_bits", step_bits), ("value_bits", value_bits)):
            if not isinstance(w, int) or not 1 <= w <= 32:
                raise ValueError(f"QAccelerator {name}: expected 1..32, got {w!r}")
        self.rows, self.cols = rows, cols
        self.memmap = mm = MemMap(rows, cols)
        self.actions = action_set(n_actions)
        self.n_actions = n_actions
        self.value_bits = value_bits
        self.word_bits = self.actions.bits + value_bits
        self.episode_bits, self.step_bits = episode_bits, step_bits
        self.env_init = None if env_init is None else [int(w) for w in env_init]
        self.policy_init = None if policy_init is None else [int(w) for w in policy_init]
        self.has_trace = bool(trace)
        self.dynamic = bool(dynamic)
        self.ecc = code.check_mode(ecc)
        if self.ecc != "none" and self.AGENT_BITS:
            raise ValueError(f"{type(self).__name__}: no memory code on the two-agent top (ecc {ecc!r})")
        if blocks is None:
            blocks = self.BLOCKS()
        if not isinstance(blocks, self.BLOCKS):
            raise TypeError(f"{type(self).__name__} blocks: expected a {self.BLOCKS.__name__}, got {blocks!r}")
        self.blocks = blocks
        self.registers = None
        self.instances = None
        self.record_layout = record.layout(episode_bits, step_bits, self.AGENT_BITS, ecc=self.ecc != "none")
        members = {
            "episodes": In(episode_bits),
            "max_steps": In(step_bits),
            "start_a": In(mm.row_bits),
            "start_b": In(mm.col_bits),
            "epsilon": In(EPSILON_BITS),
            "seed": In(32),
            "slippery": In(1),
            **({"random_starts": In(1)} if self.has_random_starts else {}),
            "start": In(1),
            "busy": Out(1),
            "done": Out(1),
            "wr_ignored": Out(1),
            "env_wr": Out(memory.WritePort.Signature(addr_width=mm.addr_bits, shape=self.tile_bits)),
            "policy_wr": Out(memory.WritePort.Signature(addr_width=mm.addr_bits, shape=self.word_bits)),
            "results": Out(stream.Signature(self.record_layout)),
            **ecc_status_members(self.ecc),
        }
        if self.has_trace:
            members["trace"] = Out(trace_signature(rows, cols, n_actions, episode_bits, step_bits))
        super().__init__(members, src_loc_at=1 + src_loc_at)

    @classmethod
    def from_image(cls, image, *, episode_bits=DEFAULT_COUNTER_BITS,
                   step_bits=DEFAULT_COUNTER_BITS, trace=True, dynamic=True, ecc="none", random_starts=False):
        """An accelerator sized for the :class:`qaccel.pack.Image` ``image`` with its SRAMs
        initialised from ``image.env`` and ``image.policy``; ``walls`` when ``image.tile_bits`` is 3."""
        mm = image.memmap
        return cls(mm.rows, mm.cols, image.n_actions, image.value_bits,
                   episode_bits=episode_bits, step_bits=step_bits,
                   env_init=image.env, policy_init=image.policy, trace=trace, dynamic=dynamic,
                   ecc=ecc, walls=image.tile_bits == WALL_TILE_BITS, random_starts=random_starts, src_loc_at=1)

    def sram_options(self, **options):
        """Keyword arguments of the SRAM factories: ``options``, and ``ecc`` when there is a code."""
        return options if self.ecc == "none" else {**options, "ecc": self.ecc}

    def elaborate(self, platform):
        """The top of Fig 3.13: its blocks and registers, the one-cycle step, control, record, ports, trace."""
        m = Module()
        blk = self._add_blocks(m)
        s = self._new_registers()
        s.busy, s.accept = self._drive_busy(m, s.running)
        self._drive_step(m, blk, s)
        self._drive_control(m, blk, s)
        self._drive_record(m, blk, s)
        drive_write_ports_and_status(m, self, blk.env_sram, blk.action_sram, s.busy, s.started, s.wr_ignored)
        if self.has_trace:
            self._drive_trace(m, blk, s)
        self.registers = {name: getattr(s, name) for name in REGISTERS + tuple(
            explore.extra_registers(self.walls, self.has_random_starts))}
        self.instances = dict(vars(blk))
        return m

    def _add_blocks(self, m):
        """The thesis blocks, built by :attr:`blocks`, as submodules of ``m``; by submodule name."""
        made = self._memory_and_policy_blocks()
        made.update(coord_unit=self.blocks.coord_unit(self.rows, self.cols, self.n_actions))
        made.update(self._counter_blocks())
        for name, inst in made.items():
            m.submodules[name] = inst
        return SimpleNamespace(**made)

    def _memory_and_policy_blocks(self, sync_read=False, start_draw=True):
        """The two SRAMs (read synchronously with ``sync_read``; the environment ``tile_bits`` wide) and
        (``dynamic``) the PRNG, epsilon-greedy and slip blocks, by submodule name; with exploring starts
        the PRNG in any case, and (``start_draw``) the StartDraw."""
        blk, n = self.blocks, self.n_actions
        options = self.sram_options(sync_read=True) if sync_read else self.sram_options()
        env_options = {**options, "tile_bits": self.tile_bits} if self.walls else options
        made = {"env_sram": blk.env_sram(self.rows, self.cols, self.env_init, **env_options),
                "action_sram": blk.action_sram(self.rows, self.cols, n, self.value_bits, self.policy_init, **options)}
        if self.dynamic:
            made.update(prng=blk.prng(), policy=blk.policy(n), slip=blk.slip(n))
        elif self.has_random_starts:
            made.update(prng=blk.prng())
        if self.has_random_starts and start_draw:
            made.update(start_draw=blk.start_draw(self.rows, self.cols))
        return made

    def _counter_blocks(self):
        """The step and episode counters and the four comparators, by submodule name."""
        blk = self.blocks
        return dict(step_counter=blk.step_counter(self.step_bits), episode_counter=blk.episode_counter(self.episode_bits),
                    cmp_obstacle=blk.cmp_obstacle(TILE_BITS), cmp_goal=blk.cmp_goal(TILE_BITS),
                    cmp_step_limit=blk.cmp_step_limit(self.step_bits),
                    cmp_last_episode=blk.cmp_last_episode(self.episode_bits))

    def _new_registers(self):
        """The top's own registers, :data:`REGISTERS` (reset 0), as the attributes of a namespace."""
        mm = self.memmap
        widths = {"a": mm.row_bits, "b": mm.col_bits,   # the current position
                  "running": 1,                         # steps are being taken
                  "started": 1,                         # a run was started since reset
                  "wr_ignored": 1, "cfg_episodes": self.episode_bits, "cfg_max_steps": self.step_bits,
                  "cfg_start_a": mm.row_bits, "cfg_start_b": mm.col_bits, "cfg_epsilon": EPSILON_BITS,
                  "cfg_slippery": 1, **explore.extra_registers(self.walls, self.has_random_starts)}
        return SimpleNamespace(**{name: Signal(width, name=name) for name, width in widths.items()})

    def _drive_busy(self, m, running):
        """``busy`` (``running``, or a record waiting) and ``accept`` (a ``start`` taken); returned."""
        busy = Signal(name="busy")
        m.d.comb += busy.eq(running | self.results.valid)
        accept = Signal(name="accept")
        m.d.comb += accept.eq(self.start & ~busy)
        return busy, accept

    def _drive_step(self, m, blk, s):
        """The combinational step, policy read to comparators: sets ``s.na nb tile ends step chosen executed``."""
        act, env, cu = blk.action_sram, blk.env_sram, blk.coord_unit
        m.d.comb += act.rd.addr.eq(Cat(s.b, s.a))            # (a << col_bits) | b
        if self.dynamic:
            pol, slip = blk.policy, blk.slip
            m.d.comb += [
                pol.r.eq(blk.prng.next),
                pol.epsilon.eq(s.cfg_epsilon),
                pol.policy_action.eq(act.action),
                slip.r.eq(blk.prng.next),
                slip.enable.eq(s.cfg_slippery),
                slip.action_in.eq(pol.action),
            ]
            s.chosen = pol.action                       # the action after epsilon, before the slip
            s.executed = slip.action                    # the action after epsilon and slip
        else:
            s.chosen = s.executed = act.action
        m.d.comb += [cu.a.eq(s.a), cu.b.eq(s.b), cu.action.eq(s.executed)]
        s.na = Signal(self.memmap.row_bits, name="na")  # position after the move (next-state mux)
        s.nb = Signal(self.memmap.col_bits, name="nb")
        if self.walls or self.has_random_starts:
            explore.drive_move_and_read(m, self, blk, s)
        else:
            m.d.comb += [
                s.na.eq(Mux(cu.bump, s.a, cu.ta)),
                s.nb.eq(Mux(cu.bump, s.b, cu.tb)),
                env.rd.addr.eq(Cat(s.nb, s.na)),
            ]
            s.tile = env.rd.data
        tile = s.tile
        m.d.comb += [
            blk.cmp_obstacle.a.eq(tile), blk.cmp_obstacle.b.eq(int(Tile.O)),
            blk.cmp_goal.a.eq(tile), blk.cmp_goal.b.eq(int(Tile.E)),
            blk.cmp_step_limit.a.eq(blk.step_counter.next), blk.cmp_step_limit.b.eq(s.cfg_max_steps),
            blk.cmp_last_episode.a.eq(blk.episode_counter.next), blk.cmp_last_episode.b.eq(s.cfg_episodes),
        ]
        s.ends = Signal(name="ends")    # the thesis OR gates: the episode reset
        m.d.comb += s.ends.eq(blk.cmp_obstacle.eq | blk.cmp_goal.eq | blk.cmp_step_limit.eq)
        s.step = Signal(name="step")    # a step is taken this cycle
        stepping = s.running & ~s.drawing if self.has_random_starts else s.running
        m.d.comb += s.step.eq(stepping & (~s.ends | ~self.results.valid | self.results.ready))
        if self.has_random_starts:
            s.draw = Signal(name="draw")    # a start is drawn this cycle
            m.d.comb += s.draw.eq(s.running & s.drawing)

    def _drive_control(self, m, blk, s):
        """PRNG and counter controls; the configuration latch at ``accept``; the move or reset at a step."""
        accept, step, ends = s.accept, s.step, s.ends
        if self.dynamic or self.has_random_starts:
            m.d.comb += [
                blk.prng.seed.eq(self.seed),
                blk.prng.load.eq(accept),
                blk.prng.advance.eq(step | s.draw if self.has_random_starts else step),
            ]
        m.d.comb += [
            blk.step_counter.clr.eq(accept | (step & ends)),
            blk.step_counter.inc.eq(step),
            blk.episode_counter.clr.eq(accept),
            blk.episode_counter.inc.eq(step & ends),
        ]
        with m.If(accept):
            m.d.sync += [
                s.running.eq(1), s.started.eq(1), s.wr_ignored.eq(0),
                s.a.eq(self.start_a), s.b.eq(self.start_b),
                s.cfg_episodes.eq(self.episodes), s.cfg_max_steps.eq(self.max_steps),
                s.cfg_start_a.eq(self.start_a), s.cfg_start_b.eq(self.start_b),
                s.cfg_epsilon.eq(self.epsilon), s.cfg_slippery.eq(self.slippery),
            ]
            explore.drive_accept(m, self, blk, s)
        with m.Elif(step):
            with m.If(ends):             # reset mux: back to the start
                m.d.sync += [s.a.eq(s.cfg_start_a), s.b.eq(s.cfg_start_b)]
                with m.If(blk.cmp_last_episode.eq):
                    m.d.sync += s.running.eq(0)
                explore.drive_step_end(m, self, s, blk.cmp_last_episode.eq)
            with m.Else():
                m.d.sync += [s.a.eq(s.na), s.b.eq(s.nb)]
                explore.drive_step_move(m, self, s)
        if self.has_random_starts:
            with m.Elif(s.draw):
                explore.drive_draw(m, self, blk, s)

    def _drive_record(self, m, blk, s):
        """The record register, loaded by the step that ends an episode, and the ECC status if any."""
        act, env, step = blk.action_sram, blk.env_sram, s.step
        mark = None
        if self.ecc != "none":          # docs/spec.md section 10.2: both words are used by every step
            if self.walls or self.has_random_starts:
                used = explore.env_use(self, blk, s, step)
                bad = (step & act.ecc_uncorrectable) | (used & env.ecc_uncorrectable)
            else:
                used, bad = step, step & (act.ecc_uncorrectable | env.ecc_uncorrectable)
            drive_ecc_status(m, self, s.accept, [step & act.ecc_corrected, used & env.ecc_corrected],
                             [step & act.ecc_uncorrectable, used & env.ecc_uncorrectable], registered=True)
            mark = drive_episode_mark(m, s.accept, bad, step & s.ends)
        drive_record_register(m, self.results, step & s.ends, blk.episode_counter.count, s.tile,
                              blk.step_counter.next, blk.cmp_goal.eq, mark)

    def _drive_trace(self, m, blk, s):
        """The ``trace`` port: the step taken in this cycle (combinational)."""
        tr = self.trace
        m.d.comb += [
            tr.valid.eq(s.step),
            tr.episode.eq(blk.episode_counter.count),
            tr.step.eq(blk.step_counter.next),
            tr.a.eq(s.na), tr.b.eq(s.nb),
            tr.action.eq(s.executed),
            tr.tile.eq(s.tile),
            tr.chosen.eq(s.chosen),
        ]
