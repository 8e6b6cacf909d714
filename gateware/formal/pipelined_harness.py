"""The formal harness of the pipelined learner :class:`gateware.learn.pipelined.PipelinedLearner`
(docs/spec.md 9.9): the classic learner's properties that apply to its ports, and its interlock.

For formal verification only; nothing in the flow imports it. The runner is
:func:`qaccel.flow.formal.prove_pipelined`; see docs/formal.md, "The pipelined learner".

What is checked
---------------
:class:`PipelinedHarness` wraps the real learner (Q-learning, no walls, ties, starts or single
port; a small instance, :class:`PipelinedFormalConfig`) and asserts one or more of
:data:`PIPELINED_PROPERTIES`. The first five are stated as in
:class:`~gateware.formal.learner_harness.LearnerHarness` (whose checks are reused: the learner
always learns, so its ``mode`` is 0):

``position``
    The landing register (the state the next step leaves from) is inside the grid in every
    cycle, and so is the position after every step taken (``trace``).
``step_bound``
    The step count never exceeds ``max_steps``; the step number of every step taken and the
    ``steps`` of every record are in ``1 .. max_steps``.
``record_count``, ``stream``
    As for the classic learner: records transferred since the start are at most ``episodes``,
    exactly ``episodes`` when ``done``; none is lost or duplicated under back-pressure, and
    they are episodes 0, 1, 2, ... in order.
``epsilon_floor``
    The threshold is ``e0`` until the first episode has ended and ``>= e_min`` after; it
    changes only at the start and when an episode ends.
``saturation``
    ``saturated`` is sticky: it stays 1 until the next accepted start, and it is 1 exactly when a
    write of PS in this run clamped (PS's ``clamped``).
``interlock`` (its own; exact mode, ``lagged`` = 0)
    In a cycle in which a step is taken, no update of that step's row is in P1 .. PS; in a cycle
    in which P1 moves on with the maximum of its landing row (not terminal, not a bump), no
    older update of that row is in P2 .. PS.
``write_order`` (both modes)
    The writes are the steps' updates in step order, each exactly once: the harness keeps the
    (state, action) of the last four steps taken; every write is of the oldest step not yet
    written, never more than S steps are unwritten, and none is when ``done``.

How: every property is proven by k-induction (depth 4, :data:`qaccel.flow.formal.PROVE_DEPTH`) with
the helper lemmas of :func:`_helpers` (asserted, never assumed): the configuration registers equal the harness's
latch; the step count and ``last_cut`` against ``max_steps``; the episode register against the
records and the flush (no step pending while flushing); for ``write_order``, that the steps unwritten
are the stages valid and each valid stage holds the (state, action) of its step in the harness's
buffer, the oldest in PS; for ``epsilon_floor``, the schedule's ``e_next >= e_min``.

Assumptions
-----------
Only at an accepted ``start``: ``episodes >= 1``, ``max_steps >= 1``, ``start_a < rows``,
``start_b < cols``, ``seed != 0``. Every other input is free in every cycle, ``lagged`` (exact
and lagged runs), the rewards, ``slippery``, ``ready``, the host's write ports and read-back
address; ``rst`` too.

Internals
---------
The learner keeps its registers in a namespace local to ``elaborate`` (no ``registers`` hook like
the classic learner's). The harness builds a subclass (:func:`probed`) whose ``_registers`` keeps
that namespace as ``probe``; it reads the pipeline registers P1 .. PS (``probe.p``), the landing
register, the step count, the epsilon schedule and the interlock's ``take`` / ``move1`` from it.
No statement of the learner is changed.
"""

from dataclasses import dataclass
from types import SimpleNamespace

from amaranth.hdl import Cat, Const, Fragment, Module, Signal

from qaccel.learnconfig import FRACTION_BITS

from .learner_harness import LearnerFormalConfig, LearnerHarness, _Checks, free_inputs
from .pipelined_broken import pipelined_class_for, pipelined_mutation_name

__all__ = ["PIPELINED_PROPERTIES", "pipelined_property_name",
           "PipelinedFormalConfig", "PIPELINED_DEFAULT_CONFIG", "probed", "PipelinedHarness"]

#: The pipelined learner's properties, in the order of docs/formal.md.
PIPELINED_PROPERTIES = ("position", "step_bound", "record_count", "stream", "epsilon_floor", "saturation",
                        "interlock", "write_order")

#: The harness's step buffer: the last 4 steps taken (at most S = 3 are unwritten, and one is taken).
_BUF = 4


def pipelined_property_name(p):
    """``p`` if it is a name of :data:`PIPELINED_PROPERTIES`; ValueError otherwise."""
    if p not in PIPELINED_PROPERTIES:
        raise ValueError(f"unknown pipelined property {p!r}; expected one of {', '.join(PIPELINED_PROPERTIES)}")
    return p


@dataclass(frozen=True)
class PipelinedFormalConfig(LearnerFormalConfig):
    """The pipelined learner instance a check is about: :class:`LearnerFormalConfig`'s grid, actions, W and
    counter widths, and S = ``stages`` (3; ``write_order`` needs 3)."""

    stages: int = 3

    @property
    def name(self):
        return f"{super().name}_p{self.stages}"


#: The default instance: 2x3 grid, 4 actions, W = 4, 3-bit counters, 3 stages.
PIPELINED_DEFAULT_CONFIG = PipelinedFormalConfig()


def probed(cls):
    """A subclass of the learner class ``cls`` that keeps its elaboration namespace as ``probe``."""

    class Probed(cls):
        def _registers(self, m, e):
            self.probe = e
            super()._registers(m, e)

    Probed.__name__ = Probed.__qualname__ = f"Probed{cls.__name__}"
    return Probed


class PipelinedHarness(LearnerHarness):
    """Free inputs, assumptions, monitors and assertions around a
    :class:`~gateware.learn.pipelined.PipelinedLearner`.

    Parameters
    ----------
    props : iterable of str
        Properties of :data:`PIPELINED_PROPERTIES` to assert.
    config : PipelinedFormalConfig
        The instance (default :data:`PIPELINED_DEFAULT_CONFIG`).
    mutation : str or None
        A key of :data:`~gateware.formal.pipelined_broken.PIPELINED_MUTATIONS` (None: the real learner).
    helpers : bool
        Also assert the helper lemmas the properties need to be k-inductive.
    covers : bool
        Add the non-vacuity ``Cover`` statements of the properties.
    """

    def __init__(self, props, config=PIPELINED_DEFAULT_CONFIG, mutation=None, helpers=True, covers=False):
        self.props = tuple(pipelined_property_name(p) for p in props)
        self.config = config
        if "write_order" in self.props and config.stages != 3:
            raise ValueError("write_order: the harness's step buffer is for S = 3 stages")
        self.mutation = pipelined_mutation_name(mutation)
        self.helpers, self.covers = helpers, covers
        self.dut = probed(pipelined_class_for(self.mutation))(
            config.rows, config.cols, config.n_actions, config.q_bits, episode_bits=config.episode_bits,
            step_bits=config.step_bits, stages=config.stages, trace=True)
        self.inputs = free_inputs(self.dut)
        self.asserts = []

    def elaborate(self, platform):
        m = Module()
        checks = _Checks(m)
        self.asserts = checks.asserts
        m.submodules.dut = Fragment.get(self.dut, platform)   # sets ``probe``
        s = self._assumptions(m, self._drive_inputs(m))
        self._monitors(m, s)
        self._epsilon_monitor(m, s)
        self._saturation_monitor(m, s)
        self._order_monitor(m, s)
        props = set(self.props)
        for group in PIPELINED_PROPERTIES:
            if group in props:
                getattr(self, f"_check_{group}")(checks.check, s)
        if self.helpers:
            _helpers(checks.check, props, self.config, s)
        if self.covers:
            self._covers(checks.cover, props, s)
        return m

    def _assumptions(self, m, inp):
        """The legal configuration at an accepted start; the run's configuration latched by the
        harness (``s.w``); the namespace ``s`` the (reused) checks of the classic harness read."""
        dut = self.dut
        e = dut.probe
        accept, w, w_started = self._accept_and_latch(
            m, inp, ("episodes", "max_steps", "start_a", "start_b", "alpha", "gamma", "eps_min", "decay", "lagged"))
        cb = e.mm.col_bits
        return SimpleNamespace(inp=inp, ready=inp["results_ready"], accept=accept, w=w, w_started=w_started,
                               w_learn=Const(1), e=e, reg={"a": e.land[cb:], "b": e.land[:cb]},
                               sc=SimpleNamespace(count=e.steps), eps=e.eps, res=dut.results, tr=dut.trace)

    def _saturation_monitor(self, m, s):
        """Whether a write of this run clamped (PS's ``clamped``), and last cycle's ``saturated``."""
        e = s.e
        w_sat, sat_q = Signal(), Signal()
        m.d.sync += sat_q.eq(self.dut.saturated)
        with m.If(s.accept):
            m.d.sync += w_sat.eq(0)
        with m.Elif(s.tr.w_valid & e.clamped):
            m.d.sync += w_sat.eq(1)
        s.w_sat, s.sat_q = w_sat, sat_q

    def _order_monitor(self, m, s):
        """The (state, action) of the last :data:`_BUF` steps taken, steps taken and written (mod 8)."""
        e, tr = s.e, s.tr
        n_taken, n_written = Signal(3), Signal(3)
        buf_s = [Signal(e.mm.addr_bits, name=f"buf_s{i}") for i in range(_BUF)]
        buf_c = [Signal(e.abits, name=f"buf_c{i}") for i in range(_BUF)]
        with m.If(s.accept):
            m.d.sync += [n_taken.eq(0), n_written.eq(0)]
        with m.Else():
            with m.If(tr.valid):
                m.d.sync += n_taken.eq(n_taken + 1)
                for i in range(_BUF):
                    with m.If(n_taken[:2] == i):
                        m.d.sync += [buf_s[i].eq(e.s), buf_c[i].eq(e.c)]
            with m.If(tr.w_valid):
                m.d.sync += n_written.eq(n_written + 1)
        oldest_s, oldest_c = Signal.like(buf_s[0]), Signal.like(buf_c[0])
        for i in range(_BUF):
            with m.If(n_written[:2] == i):
                m.d.comb += [oldest_s.eq(buf_s[i]), oldest_c.eq(buf_c[i])]
        unwritten = Signal(3)
        m.d.comb += unwritten.eq(n_taken - n_written)
        s.n_taken, s.n_written, s.unwritten, s.oldest_s, s.oldest_c = n_taken, n_written, unwritten, oldest_s, oldest_c
        s.m, s.buf_s, s.buf_c = m, buf_s, buf_c

    def _check_saturation(self, check, s):
        check("saturation", ~s.sat_q | self.dut.saturated | s.accept_q,
              "saturated stays 1 until the next accepted start (sticky)")
        check("saturation", self.dut.saturated == s.w_sat, "saturated == a write of the run clamped")

    def _check_interlock(self, check, s):
        e, exact = s.e, s.w_started & ~s.w["lagged"]
        clash = Cat(*[st.valid & (st.s == e.s) for st in e.p]).any()
        check("interlock", ~(exact & e.take) | ~clash,
              "exact: a step is taken only while no update of its row is in P1 .. PS")
        uses_row = e.move1 & ~e.terminal & ~e.p1_bump
        older = Cat(*[st.valid & (st.s == e.land) for st in e.p[1:]]).any()
        check("interlock", ~(exact & uses_row) | ~older,
              "exact: P1 takes its landing row's max only while no older update of it is in P2 .. PS")

    def _check_write_order(self, check, s):
        tr = s.tr
        check("write_order", ~tr.w_valid | ((s.unwritten != 0) & (tr.w_addr == s.oldest_s)
                                           & (tr.w_entry == s.oldest_c)),
              "each write is of the oldest step taken and not yet written")
        check("write_order", s.unwritten <= self.config.stages, "at most S steps unwritten")
        check("write_order", ~self.dut.done | (s.unwritten == 0), "every step's update written when done")

    def _covers(self, cover, props, s):
        """The non-vacuity covers of the selected properties."""
        cfg, tr, res, w, e = self.config, s.tr, s.res, s.w, s.e
        if "position" in props:
            cover("position", tr.valid & (tr.a == cfg.rows - 1) & (tr.b == cfg.cols - 1),
                  "a step to the last row and column")
        if "step_bound" in props:
            cover("step_bound", s.new_rec & (res.payload.last_tile <= 1) & (w["max_steps"] >= 2),
                  "an episode truncated at max_steps >= 2")
        if "record_count" in props:
            cover("record_count", self.dut.done & (w["episodes"] >= 2), "done after 2 or more episodes")
        if "stream" in props:
            cover("stream", s.stall_q & s.xfer & (res.payload.episode == 1),
                  "record 1 held while not ready, then taken")
        if "epsilon_floor" in props:
            floored = ((s.e_prev * w["decay"]) >> FRACTION_BITS) < w["eps_min"]
            cover("epsilon_floor", s.decay_ev & s.ended & floored & (s.e_prev > w["eps_min"]),
                  "the floor raises a decayed threshold to e_min, after the second episode")
        if "saturation" in props:
            cover("saturation", s.sat_q & tr.w_valid & ~e.clamped, "a write that does not clamp after one that did")
        if "interlock" in props:
            cover("interlock", ~w["lagged"] & tr.stall & Cat(*[st.valid & (st.s == e.s) for st in e.p]).any(),
                  "exact: a step waits for its row's update")
        if "write_order" in props:
            cover("write_order", tr.w_valid & (s.unwritten == cfg.stages), "a write with S steps unwritten")


def _helpers(check, props, cfg, s):
    """Assert the helper lemmas the selected properties need to be k-inductive."""
    e, w, w_started, res = s.e, s.w, s.w_started, s.res
    if not props:
        return
    check("helper:config", e.started == w_started, "started register == harness latch")
    check("helper:config", (e.cfg["episodes"] == w["episodes"]) & (e.cfg["max_steps"] == w["max_steps"])
          & (e.cfg["start_a"] == w["start_a"]) & (e.cfg["start_b"] == w["start_b"])
          & (e.cfg["alpha"] == w["alpha"]) & (e.cfg["gamma"] == w["gamma"])
          & (e.cfg["eps_min"] == w["eps_min"]) & (e.cfg["decay"] == w["decay"])
          & (e.cfg["lagged"] == w["lagged"]), "latched configuration == harness latch")
    check("helper:config", (w["start_a"] < cfg.rows) & (w["start_b"] < cfg.cols), "start inside the grid")
    check("helper:config", ~w_started | ((w["episodes"] >= 1) & (w["max_steps"] >= 1)),
          "episodes, max_steps >= 1 once started")
    check("helper:config", ~(e.running | res.valid) | w_started, "running, valid only once started")
    if "step_bound" in props:
        check("helper:steps", ~e.running | (e.steps <= w["max_steps"]), "running: steps <= max_steps")
        check("helper:steps", ~(e.running & e.last) | (e.steps >= 1), "a step pending its end: steps >= 1")
        check("helper:steps", ~(e.running & e.last) | (e.last_cut == (e.steps == w["max_steps"])),
              "last_cut == the pending step reached max_steps")
        check("helper:steps", ~(e.running & ~e.last) | e.ep_first | (e.steps < w["max_steps"]),
              "no step pending: an episode begins or steps < max_steps")
    if props & {"record_count", "stream"}:
        check("helper:episodes", w_started | (e.episode == 0), "not started: episode == 0")
        check("helper:episodes", ~e.running | e.flushing | (e.episode < w["episodes"]),
              "running, not flushing: episode < episodes")
        check("helper:episodes", ~e.flushing | e.running, "flushing only while running")
        check("helper:episodes", ~e.flushing | ~e.last, "flushing: no step pending its end")
        check("helper:episodes", ~(w_started & (~e.running | e.flushing)) | (e.episode == w["episodes"]),
              "flushing or finished: episode == episodes")
        check("helper:episodes", s.n_rec + res.valid == e.episode, "records transferred + pending == episodes ended")
        check("helper:episodes", ~res.valid | (res.payload.episode + 1 == e.episode),
              "pending record is the last episode ended")
    if "write_order" in props:
        p = e.p
        n_valid = sum((st.valid.as_unsigned() for st in p), Const(0, 3))
        check("helper:order", s.unwritten == n_valid, "steps unwritten == stages valid")
        check("helper:order", e.running | (n_valid == 0), "not running: no stage valid")
        index, held = s.n_written[:2], Const(1)
        for st in reversed(p):                 # PS holds the oldest step unwritten, then P(S-1), ...
            entry_s, entry_c = Signal.like(st.s, name=f"hbuf_{st.s.name}"), Signal.like(st.c, name=f"hbuf_{st.c.name}")
            for i in range(_BUF):
                with s.m.If(index == i):
                    s.m.d.comb += [entry_s.eq(s.buf_s[i]), entry_c.eq(s.buf_c[i])]
            held = held & (~st.valid | ((st.s == entry_s) & (st.c == entry_c)))
            index = (index + st.valid)[:2]
        check("helper:order", held, "each valid stage holds its step's state and action, oldest in PS")
    if "epsilon_floor" in props:
        check("helper:epsilon", ~w_started | (e.eps.e_next >= w["eps_min"]), "schedule's e_next >= e_min once started")
