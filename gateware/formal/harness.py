"""The formal harness: assumptions, monitors and the properties of :class:`gateware.tops.thesis.QAccelerator`.

For formal verification only; nothing in the flow imports it. The runner that
writes the ``.sby`` files and calls yowasp-sby is :mod:`qaccel.flow.formal`; see
docs/formal.md.

What is proven
--------------
:class:`FormalHarness` wraps the real accelerator (a small instance, see
:class:`~gateware.formal.config.FormalConfig`) and adds ``Assume`` statements
for a legal configuration and ``Assert`` statements for one or more of the
properties in :data:`~gateware.formal.config.PROPERTIES`:

``position`` (a)
    The position register ``(a, b)`` is inside the grid in every cycle, and so
    is the position after every step taken (the ``trace`` port).
``step_bound`` (b)
    The step counter never exceeds ``max_steps``; the step number of every
    step taken (``trace.step``) and the ``steps`` field of every record are in
    ``1 .. max_steps``.
``episode_length`` (c)
    Every episode ends within ``max_steps`` steps. The harness counts the
    steps itself (``trace.valid`` pulses since the last record was loaded into
    the output register), independently of the accelerator's step counter:
    the count never exceeds ``max_steps``, and it equals the ``steps`` field
    of the record that ends the episode.
``record_count`` (d)
    The harness counts the records transferred (``valid & ready``) since the
    accepted ``start``: never more than ``episodes``, and exactly ``episodes``
    whenever ``done`` is 1.
``stream`` (e)
    Under every pattern of ``ready`` no record is lost or duplicated: the
    ``episode`` fields of the records transferred since the accepted
    ``start`` are 0, 1, 2, ... in order, no record is transferred beyond
    ``episodes``, all ``episodes`` records have been transferred when ``done``
    is 1, and ``valid`` and ``payload`` do not change in the cycle after one
    in which ``valid & ~ready``.
``prng_nonzero`` (f)
    The xorshift32 state is never 0.

The configuration the properties refer to is the one latched by the harness
itself at the accepted ``start`` (``start & ~busy``), from the accelerator's
inputs, so the properties speak about the interface; the inputs are free (any
value in any cycle) otherwise.

Assumptions
-----------
Only in the cycle of an accepted ``start``: ``episodes >= 1``,
``max_steps >= 1``, ``start_a < rows``, ``start_b < cols``, ``seed != 0`` --
the conditions :meth:`qaccel.runconfig.RunConfig.make` and :mod:`qaccel.maps`
enforce. Nothing else is assumed: ``epsilon``, ``slippery``, ``ready``,
``start`` and both SRAM write ports are free inputs in every cycle, the
synchronous reset ``rst`` is a free input too (so every property also holds
across a reset in any cycle), and since the write ports may write any word
while the accelerator is idle, the SRAM contents at a start are arbitrary:
the properties hold for every map and every policy. In the k-induction step
the memories (like every register) start from an arbitrary state.

Helper invariants
-----------------
k-induction needs the properties to be inductive. Each property comes with a
few *helper* assertions (white-box lemmas about the accelerator's internal
registers, see :func:`_helpers`) that make it so; they are asserted --
proven together with the property -- never assumed. The internal registers
and blocks come from the top's verification hook:
:attr:`QAccelerator.registers <gateware.tops.thesis.QAccelerator>` (``a``, ``b``,
``running``, ``started``, ``cfg_*``) and ``QAccelerator.instances``
(``step_counter``, ``episode_counter``, ``prng``), both set by its
``elaborate``.

Broken variants
---------------
With ``mutation`` (a key of :data:`~gateware.formal.broken.MUTATIONS`) the
harness builds the top with the faulty block in place
(:func:`~gateware.formal.broken.blocks_for`, the top's ``blocks`` argument),
or, for the two ready-wire faults, corrupts the ``ready`` wire itself. A
broken variant is checked without the helper lemmas (``helpers=False``), so
the failure sby reports is a trace from reset that violates the property
itself.

Non-vacuity
-----------
With ``covers=True`` the harness adds one ``Cover`` per property for a
situation its assertions are about (a step into the last row and column, an
episode truncated at ``max_steps`` >= 2, ``done`` after two or more episodes,
a record held while ``ready`` is low and then taken, ...); sby must reach
each one from reset, so the assumptions do not make a property vacuous. The
refuted broken variants show the same from the other side.
"""

from types import SimpleNamespace

from amaranth.hdl import Assert, Assume, Cover, Elaboratable, Fragment, Module, Mux, Signal

from gateware.blocks.env_sram import TILE_BITS
from gateware.blocks.epsilon_greedy import EPSILON_BITS
from gateware.tops.thesis import QAccelerator
from ..tops import top_class
from .broken import MUTATIONS, blocks_for, mutation_name
from .config import DEFAULT_CONFIG, property_name

__all__ = ["FormalHarness"]


class FormalHarness(Elaboratable):
    """Free inputs, assumptions, monitors and assertions around a :class:`~gateware.tops.thesis.QAccelerator`.

    Parameters
    ----------
    props : iterable of str
        Properties to assert (names of :data:`~gateware.formal.config.PROPERTIES`
        or letters a..f).
    config : FormalConfig
        The instance (default :data:`~gateware.formal.config.DEFAULT_CONFIG`).
    mutation : str or None
        A key of :data:`~gateware.formal.broken.MUTATIONS`: the broken variant to
        build (None: the real design).
    helpers : bool
        Also assert the helper lemmas the properties need to be k-inductive.
    covers : bool
        Add the non-vacuity ``Cover`` statements of the properties.

    All inputs of the accelerator are inputs of the harness (:meth:`ports`);
    ``ready`` is the consumer's ``results.ready``. :attr:`dut` is the
    accelerator (trace outputs on); :attr:`asserts` lists ``(group, message,
    src_loc)`` of each assertion once the harness is elaborated, for
    :meth:`describe`.
    """

    def __init__(self, props, config=DEFAULT_CONFIG, mutation=None, helpers=True, covers=False):
        self.props = tuple(property_name(p) for p in props)
        self.covers = covers
        self.config = config
        self.mutation = mutation_name(mutation)
        self.helpers = helpers
        if config.arch == "thesis":
            self.dut = QAccelerator(config.rows, config.cols, config.n_actions, config.value_bits,
                                    episode_bits=config.episode_bits, step_bits=config.step_bits,
                                    trace=True, blocks=blocks_for(self.mutation))
        else:   # the block-RAM tops: the properties by BMC (no helper lemmas; only the ready-wire mutations)
            if helpers or (self.mutation is not None and MUTATIONS[self.mutation].block is not None):
                raise ValueError(f"FormalHarness: the {config.arch} top is checked by BMC, without helper "
                                 "lemmas or block mutations")
            top = top_class(config.arch, config.agents)
            self.dut = top(config.rows, config.cols, config.n_actions, config.value_bits,
                           episode_bits=config.episode_bits, step_bits=config.step_bits,
                           trace=config.agents == 1)
            if config.agents != 1 and set(self.props) - {"record_count", "stream"}:
                raise ValueError("FormalHarness: the two-agent top has no trace port; record_count and "
                                 "stream only")
        d = self.dut
        self.episodes = Signal(config.episode_bits)
        self.max_steps = Signal(config.step_bits)
        self.start_a = Signal(d.memmap.row_bits)
        self.start_b = Signal(d.memmap.col_bits)
        self.epsilon = Signal(EPSILON_BITS)
        self.seed = Signal(32)
        self.slippery = Signal()
        self.start = Signal()
        self.ready = Signal()
        self.env_wr_addr = Signal(d.memmap.addr_bits)
        self.env_wr_data = Signal(TILE_BITS)
        self.env_wr_en = Signal()
        self.policy_wr_addr = Signal(d.memmap.addr_bits)
        self.policy_wr_data = Signal(d.word_bits)
        self.policy_wr_en = Signal()
        self.asserts = []      # (group, message, src_loc) of each assertion, in order

    def ports(self):
        return [self.episodes, self.max_steps, self.start_a, self.start_b, self.epsilon, self.seed,
                self.slippery, self.start, self.ready, self.env_wr_addr, self.env_wr_data,
                self.env_wr_en, self.policy_wr_addr, self.policy_wr_data, self.policy_wr_en]

    def elaborate(self, platform):
        m = Module()
        dut = self.dut
        self.asserts = []
        # Elaborated here, not later as a plain submodule, so that its registers and
        # block instances (the verification hook) exist for the assertions below.
        m.submodules.dut = Fragment.get(dut, platform)
        self._drive_inputs(m)
        s = self._assumptions(m)
        self._monitors(m, s)

        def check(group, cond, message):
            # src_loc_at=1: the assertion's source location (which sby reports when
            # it fails) is the line of the check() call, one per assertion.
            prop = Assert(cond, f"{group}: {message}", src_loc_at=1)
            self.asserts.append((group, message, prop.src_loc))
            m.d.comb += prop

        props = set(self.props)
        self._check_trace(check, props, s)
        if s.agents == 2:     # the two-agent top: records counted per agent
            self._check_agents(m, check, props, s)
        single = props if s.agents == 1 else props - {"record_count", "stream"}   # checked above if 2 agents
        self._check_records(check, single, s)
        if "prng_nonzero" in props:
            check("prng_nonzero", s.prng.state != 0, "PRNG state != 0")

        # --- helper lemmas (k-induction strengthening) --------------------------------------------
        if self.helpers:
            _helpers(check, props, self.config, s.reg, s.sc, s.ec, s.res, s.w_started, s.w_episodes, s.w_max,
                     s.w_start_a, s.w_start_b, s.n_rec, s.ep_cur)
        if self.covers:
            self._covers(m, props, s)
        return m

    def _drive_inputs(self, m):
        """Drive the accelerator's inputs from the harness's; the ready wire: the consumer's
        ready, or a faulty one (the mutations of no block)."""
        dut = self.dut
        res = dut.results
        m.d.comb += [
            dut.episodes.eq(self.episodes), dut.max_steps.eq(self.max_steps),
            dut.start_a.eq(self.start_a), dut.start_b.eq(self.start_b),
            dut.epsilon.eq(self.epsilon), dut.seed.eq(self.seed), dut.slippery.eq(self.slippery),
            dut.start.eq(self.start),
            dut.env_wr.addr.eq(self.env_wr_addr), dut.env_wr.data.eq(self.env_wr_data),
            dut.env_wr.en.eq(self.env_wr_en),
            dut.policy_wr.addr.eq(self.policy_wr_addr), dut.policy_wr.data.eq(self.policy_wr_data),
            dut.policy_wr.en.eq(self.policy_wr_en),
        ]
        if self.mutation == "ready_ignored":
            m.d.comb += res.ready.eq(1)
        elif self.mutation == "ready_registered":
            ready_q = Signal()
            m.d.sync += ready_q.eq(self.ready)
            m.d.comb += res.ready.eq(ready_q)
        else:
            m.d.comb += res.ready.eq(self.ready)

    def _assumptions(self, m):
        """The legal configuration, assumed at an accepted start, and the run's configuration
        latched by the harness: the namespace ``s`` of the signals the checks use."""
        cfg, dut = self.config, self.dut
        eb, sb = cfg.episode_bits, cfg.step_bits
        accept = Signal()
        m.d.comb += accept.eq(self.start & ~dut.busy)
        legal = ((self.episodes >= 1) & (self.max_steps >= 1) & (self.start_a < cfg.rows)
                 & (self.start_b < cfg.cols) & (self.seed != 0))
        m.d.comb += Assume(~accept | legal, "legal configuration at start")

        w_started = Signal()
        w_episodes = Signal(eb)
        w_max = Signal(sb)
        w_start_a = Signal.like(self.start_a)
        w_start_b = Signal.like(self.start_b)
        with m.If(accept):
            m.d.sync += [w_started.eq(1), w_episodes.eq(self.episodes), w_max.eq(self.max_steps),
                         w_start_a.eq(self.start_a), w_start_b.eq(self.start_b)]
        blk = dut.instances
        return SimpleNamespace(accept=accept, w_started=w_started, w_episodes=w_episodes, w_max=w_max,
                               w_start_a=w_start_a, w_start_b=w_start_b, reg=dut.registers,
                               sc=blk.get("step_counter"), ec=blk.get("episode_counter"), prng=blk.get("prng"),
                               res=dut.results, tr=getattr(dut, "trace", None), agents=getattr(dut, "agents", 1))

    def _monitors(self, m, s):
        """Transfers, last cycle's valid, ready, stall and payload, new records; the steps of the
        episode and the records transferred, counted by the harness."""
        eb, sb, res, tr = self.config.episode_bits, self.config.step_bits, s.res, s.tr
        xfer = Signal()                       # a record is transferred to the consumer
        m.d.comb += xfer.eq(res.valid & self.ready)
        valid_q = Signal()                    # last cycle's valid / DUT-side ready / stall
        dready_q = Signal()
        stall_q = Signal()
        payload_q = Signal.like(res.payload.as_value())
        m.d.sync += [valid_q.eq(res.valid), dready_q.eq(res.ready),
                     stall_q.eq(res.valid & ~self.ready), payload_q.eq(res.payload.as_value())]
        # A record was loaded into the output register at the last clock edge.
        new_rec = Signal()
        m.d.comb += new_rec.eq(res.valid & (~valid_q | dready_q))

        # (c) steps of the current episode, counted by the harness (saturating).
        ep_len = Signal(sb + 2)
        ep_cur = Signal(sb + 2)
        m.d.comb += ep_cur.eq(Mux(new_rec, 0, ep_len))
        with m.If(s.accept):
            m.d.sync += ep_len.eq(0)
        with m.Elif((tr.valid if tr is not None else 0) & (ep_cur != (1 << (sb + 2)) - 1)):
            m.d.sync += ep_len.eq(ep_cur + 1)
        with m.Else():
            m.d.sync += ep_len.eq(ep_cur)

        # (d), (e) records transferred since the accepted start (saturating).
        n_rec = Signal(eb + 2)
        with m.If(s.accept):
            m.d.sync += n_rec.eq(0)
        with m.Elif(xfer & (n_rec != (1 << (eb + 2)) - 1)):
            m.d.sync += n_rec.eq(n_rec + 1)
        s.xfer, s.stall_q, s.payload_q, s.new_rec = xfer, stall_q, payload_q, new_rec
        s.ep_len, s.ep_cur, s.n_rec = ep_len, ep_cur, n_rec

    def _check_trace(self, check, props, s):
        """Properties (a), (b), (c): the position, the step bound, the episode length."""
        cfg, reg, tr, res, w_max = self.config, s.reg, s.tr, s.res, s.w_max
        if "position" in props:
            check("position", reg["a"] < cfg.rows, "row register a < rows")
            check("position", reg["b"] < cfg.cols, "column register b < cols")
            check("position", ~tr.valid | ((tr.a < cfg.rows) & (tr.b < cfg.cols)),
                  "position after each step inside the grid")
        if "step_bound" in props:
            check("step_bound", s.sc.count <= w_max, "step counter <= max_steps")
            check("step_bound", ~tr.valid | ((tr.step >= 1) & (tr.step <= w_max)),
                  "step number of each step in 1..max_steps")
            check("step_bound", ~res.valid | ((res.payload.steps >= 1) & (res.payload.steps <= w_max)),
                  "record steps in 1..max_steps")
        if "episode_length" in props:
            check("episode_length", s.ep_len <= w_max, "steps counted in an episode <= max_steps")
            check("episode_length", ~s.new_rec | (res.payload.steps == s.ep_len),
                  "a record's steps equal the steps counted in its episode")

    def _check_agents(self, m, check, props, s):
        """Properties (d), (e) of the two-agent top: records counted per agent."""
        eb, res, xfer, w_episodes = self.config.episode_bits, s.res, s.xfer, s.w_episodes
        n_agent = [Signal(eb + 2, name=f"n_rec_{a}") for a in range(2)]
        for a, cnt in enumerate(n_agent):
            with m.If(s.accept):
                m.d.sync += cnt.eq(0)
            with m.Elif(xfer & (res.payload.agent == a) & (cnt != (1 << (eb + 2)) - 1)):
                m.d.sync += cnt.eq(cnt + 1)
        if "record_count" in props:
            for a, cnt in enumerate(n_agent):
                check("record_count", cnt <= w_episodes, f"agent {a}: records transferred <= episodes")
                check("record_count", ~self.dut.done | (cnt == w_episodes),
                      f"agent {a}: records transferred == episodes when done")
        if "stream" in props:
            mine = Mux(res.payload.agent, n_agent[1], n_agent[0])
            check("stream", ~xfer | ((res.payload.episode == mine[:eb]) & (mine < w_episodes)),
                  "each agent's transferred records are episodes 0, 1, 2, ... < episodes, in order")
            check("stream", ~s.stall_q | (res.valid & (res.payload.as_value() == s.payload_q)),
                  "valid and payload held while valid & ~ready")

    def _check_records(self, check, props, s):
        """Properties (d), (e) of a single-agent top: the records transferred, in order."""
        eb, res, n_rec, w_episodes, done = self.config.episode_bits, s.res, s.n_rec, s.w_episodes, self.dut.done
        if "record_count" in props:
            check("record_count", n_rec <= w_episodes, "records transferred <= episodes")
            check("record_count", ~done | (n_rec == w_episodes),
                  "records transferred == episodes when done")
        if "stream" in props:
            check("stream", ~s.xfer | ((res.payload.episode == n_rec[:eb]) & (n_rec < w_episodes)),
                  "transferred records are episodes 0, 1, 2, ... < episodes, in order")
            check("stream", ~done | (n_rec == w_episodes), "all records transferred when done")
            check("stream", ~s.stall_q | (res.valid & (res.payload.as_value() == s.payload_q)),
                  "valid and payload held while valid & ~ready")

    def _covers(self, m, props, s):
        """The covers: the antecedents of the properties are reachable (non-vacuity)."""
        cfg, tr, res, w_max, new_rec = self.config, s.tr, s.res, s.w_max, s.new_rec

        def cover(group, cond, message):
            m.d.comb += Cover(cond, f"{group}: {message}", src_loc_at=1)
        truncated = new_rec & (res.payload.last_tile <= 1)       # S or T: step limit
        if "position" in props:
            cover("position", tr.valid & (tr.a == cfg.rows - 1) & (tr.b == cfg.cols - 1),
                  "a step to the last row and column")
        if "step_bound" in props:
            cover("step_bound", truncated & (w_max >= 2), "an episode truncated at max_steps >= 2")
        if "episode_length" in props:
            cover("episode_length", truncated & (s.ep_len == w_max) & (w_max >= 2),
                  "an episode of max_steps >= 2 counted steps")
        if "record_count" in props:
            cover("record_count", self.dut.done & (s.w_episodes >= 2), "done after 2 or more episodes")
        if "stream" in props:
            cover("stream", s.stall_q & s.xfer & (res.payload.episode == 1),
                  "record 1 held while not ready, then taken")
        if "prng_nonzero" in props:
            cover("prng_nonzero", tr.valid & (s.prng.state == 0x80000000), "a step from state 0x80000000")

    def describe(self, src_loc):
        """``"group: message"`` of the assertion at ``src_loc`` (file, line), or None."""
        for group, message, loc in self.asserts:
            if tuple(loc) == tuple(src_loc):
                return f"{group}: {message}"
        return None


def _helpers(check, props, cfg, reg, sc, ec, res, w_started, w_episodes, w_max, w_start_a,
             w_start_b, n_rec, ep_cur):
    """Assert the helper lemmas the selected properties need to be k-inductive.

    All are facts about reachable states that plain k-induction cannot see
    (an arbitrary start state of the induction step may violate them for any
    number of cycles, e.g. a latched start outside the grid while idle).
    """
    if props:
        check("helper:config", reg["started"] == w_started, "started register == harness latch")
        check("helper:config", (reg["cfg_episodes"] == w_episodes) & (reg["cfg_max_steps"] == w_max)
              & (reg["cfg_start_a"] == w_start_a) & (reg["cfg_start_b"] == w_start_b),
              "latched configuration == harness latch")
        check("helper:config", (w_start_a < cfg.rows) & (w_start_b < cfg.cols), "start inside the grid")
        check("helper:config", ~w_started | ((w_episodes >= 1) & (w_max >= 1)),
              "episodes, max_steps >= 1 once started")
        check("helper:config", ~reg["running"] | w_started, "running only once started")
        check("helper:config", ~res.valid | w_started, "valid only once started")
    if props & {"step_bound", "episode_length"}:
        check("helper:steps", ~reg["running"] | (sc.count < w_max), "running: step counter < max_steps")
        check("helper:steps", reg["running"] | (sc.count == 0), "not running: step counter == 0")
        check("helper:steps", ~res.valid | ((res.payload.steps >= 1) & (res.payload.steps <= w_max)),
              "record steps in 1..max_steps")
    if "episode_length" in props:
        check("helper:episode_length", ep_cur == sc.count, "harness step count == step counter")
    if props & {"record_count", "stream"}:
        check("helper:episodes", ~reg["running"] | (ec.count < w_episodes),
              "running: episode counter < episodes")
        check("helper:episodes", reg["running"] | ~w_started | (ec.count == w_episodes),
              "finished: episode counter == episodes")
        check("helper:episodes", w_started | (ec.count == 0), "not started: episode counter == 0")
        check("helper:episodes", n_rec + res.valid == ec.count,
              "records transferred + record pending == episodes ended")
        check("helper:episodes", ~res.valid | (res.payload.episode + 1 == ec.count),
              "pending record is the last episode ended")
