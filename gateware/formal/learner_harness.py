"""The formal harness of the learner top :class:`gateware.learn.learner.QLearner`, and of its update datapath alone.

For formal verification only; nothing in the flow imports it. The runner is
:func:`qaccel.flow.formal.prove_learner`; see docs/formal.md, "The learner top".

What is proven
--------------
:class:`LearnerHarness` wraps the real learner (a small instance,
:class:`LearnerFormalConfig`) and asserts one or more of
:data:`TOP_PROPERTIES`; :class:`QUpdateHarness` checks the last property of
:data:`LEARNER_PROPERTIES` on :class:`~gateware.learn.q_update.QUpdate` alone:

``position``
    The position registers satisfy ``a < rows``, ``b < cols`` in every
    cycle, and so does the position after every step taken (``trace``).
``step_bound``
    The step counter never exceeds ``max_steps``; the step number of every
    step taken and the ``steps`` of every record are in ``1 .. max_steps``.
``record_count``
    Records transferred (``valid & ready``) since the accepted ``start`` are
    never more than ``episodes``, and exactly ``episodes`` whenever ``done``.
``stream``
    No record is lost or duplicated under back-pressure: after a cycle with
    ``valid & ~ready``, ``valid`` is still 1 and ``payload`` unchanged, and
    the records transferred are episodes 0, 1, 2, ... in order.
``epsilon_floor``
    The schedule's threshold ``e`` (e = e0 at the start, then max(e_min,
    (e * decay) >> 16) after each episode of a learning run): ``e >= e_min``
    once an episode of a learning run has ended; ``e == e0`` until then (for
    a whole run of the policy, ``mode`` 1, where it never decays); ``e``
    changes only at the start and in the cycle after an episode of a
    learning run ended. That the decayed value is exactly
    ``max(e_min, (e * decay) >> 16)`` is not proven: see docs/formal.md.
``saturation``
    Whenever an update lane writes, it writes exactly one entry, with the
    run's alpha and gamma, the value of its QUpdate, which is the clamp to W
    bits of the exact update of the lane's operands (computed by the
    harness without any truncation: never a wrap), and its ``clamped`` is 1
    exactly when that exact update lies outside W bits. The ``saturated``
    output is 1 exactly when an update of the run did.
``lanes_disjoint``
    The two lanes never write the same entry in one cycle (the contract of
    :class:`~gateware.learn.qtable_memory.QTableMemory`'s two write ports).
``update_exact``
    QUpdate alone, all inputs free: ``new == clamp(q_old + ((alpha * (rho +
    ((gamma * m) >> 16) - q_old)) >> 16))`` computed exactly, and ``clamped``
    is 1 exactly when that unclamped result lies outside W bits.

Assumptions
-----------
Only in the cycle of an accepted ``start`` (``start & ~busy``):
``episodes >= 1``, ``max_steps >= 1``, ``start_a < rows``, ``start_b <
cols``, ``seed != 0`` (what :class:`qaccel.learnconfig.LearnConfig` and
:mod:`qaccel.maps` enforce). Every other input of the learner is free in
every cycle: ``mode`` and ``sarsa`` (so Q-learning, SARSA and policy runs
are all covered), alpha, gamma, e0, e_min, decay, the three rewards,
``slippery``, ``ready``, both host write ports (the environment SRAM and the
Q memory are written arbitrarily while idle, so at a start the map and the
Q-table are arbitrary) and both read-back addresses; the reset ``rst`` is a
free input too. In the induction step every register and memory starts
from an arbitrary state.

Helper lemmas
-------------
As for the inference top, a few white-box lemmas about the learner's
registers (:attr:`QLearner.registers <gateware.learn.learner.QLearner>`) and
blocks (``QLearner.instances``) make the properties k-inductive; they are
asserted, never assumed (see :func:`_helpers`). ``epsilon_floor`` needs one
about the schedule's second register ``e_next`` (``>= e_min``), which
:class:`~gateware.learn.epsilon_schedule.EpsilonSchedule` exposes as an output for
verification.
"""

from dataclasses import dataclass
from types import SimpleNamespace
from typing import NamedTuple

from amaranth.hdl import (Assert, Assume, Cat, Const, Cover, Elaboratable, Fragment, Module, Signal, Value)
from amaranth.lib.wiring import In

from qaccel.learnconfig import FRACTION_BITS

from gateware.learn.learner import QLearner
from .learner_broken import learner_blocks_for, learner_mutation_name

__all__ = ["LEARNER_PROPERTIES", "TOP_PROPERTIES", "learner_property_name", "LearnerFormalConfig",
           "LEARNER_DEFAULT_CONFIG", "exact_update", "is_clamp", "LearnerHarness"]

#: The learner properties, in the order of docs/formal.md; the last is of QUpdate alone.
LEARNER_PROPERTIES = ("position", "step_bound", "record_count", "stream", "epsilon_floor", "saturation",
                      "lanes_disjoint", "update_exact")
#: The properties of the learner top (:class:`LearnerHarness`).
TOP_PROPERTIES = LEARNER_PROPERTIES[:-1]


def learner_property_name(p):
    """``p`` if it is a name of :data:`LEARNER_PROPERTIES`; ValueError otherwise."""
    if p not in LEARNER_PROPERTIES:
        raise ValueError(f"unknown learner property {p!r}; expected one of {', '.join(LEARNER_PROPERTIES)}")
    return p


@dataclass(frozen=True)
class LearnerFormalConfig:
    """The learner instance a proof is about: ``rows`` x ``cols`` grid, ``n_actions`` (4 or 8),
    W = ``q_bits`` and the counter widths. ``update_exact`` uses ``q_bits`` only."""

    rows: int = 2
    cols: int = 3
    n_actions: int = 4
    q_bits: int = 4
    episode_bits: int = 3
    step_bits: int = 3

    @property
    def name(self):
        return (f"{self.rows}x{self.cols}_a{self.n_actions}_w{self.q_bits}"
                f"_e{self.episode_bits}_s{self.step_bits}")


#: The default instance: 2x3 grid (so ``b < 3`` is not trivial), 4 actions, W = 4, 3-bit counters.
LEARNER_DEFAULT_CONFIG = LearnerFormalConfig()


def exact_update(q_old, m, rho, alpha, gamma, q_bits):
    """``(raw, outside)`` of the update of docs/spec.md section 9.2 as Amaranth expressions in
    exact arithmetic (Amaranth widens every ``+``, ``-`` and ``*``; nothing is assigned to a
    narrower signal): ``raw = q_old + ((alpha * (rho + ((gamma * m) >> 16) - q_old)) >> 16)``,
    and whether it lies outside W bits."""
    q_old, m, rho = Value.cast(q_old).as_signed(), Value.cast(m).as_signed(), Value.cast(rho).as_signed()
    alpha, gamma = Value.cast(alpha).as_unsigned(), Value.cast(gamma).as_unsigned()
    t = rho + ((gamma * m) >> FRACTION_BITS)
    raw = q_old + ((alpha * (t - q_old)) >> FRACTION_BITS)
    lo, hi = -(1 << (q_bits - 1)), (1 << (q_bits - 1)) - 1
    return raw, (raw > hi) | (raw < lo)


def is_clamp(value, raw, q_bits):
    """``value == clamp_W(raw)``, written as its three cases (in range: ``raw``; above: the
    largest W-bit value; below: the smallest). The same condition as one comparison with a
    ``Mux`` of the clamp is far slower for yices (over 100 s instead of a second at W = 3)."""
    lo, hi = -(1 << (q_bits - 1)), (1 << (q_bits - 1)) - 1
    value = Value.cast(value).as_signed()
    return (((raw > hi) | (raw < lo) | (value == raw)) & (~(raw > hi) | (value == hi))
            & (~(raw < lo) | (value == lo)))


def free_inputs(dut):
    """A harness signal for every input of ``dut``, by member path (the harness's free inputs)."""
    return {path: Signal(member.shape, name="_".join(path))
            for path, member, _ in dut.signature.flatten(dut) if member.flow == In}


class _Checks:
    """The assertions of a harness, for :meth:`describe` (group, message, src_loc)."""

    def __init__(self, m):
        self.m = m
        self.asserts = []

    def check(self, group, cond, message):
        # src_loc_at=1: the source location sby reports is the line of the check() call.
        prop = Assert(cond, f"{group}: {message}", src_loc_at=1)
        if any(tuple(loc) == tuple(prop.src_loc) for _, _, loc in self.asserts):
            raise ValueError(f"two assertions at {prop.src_loc}: sby could not tell them apart")
        self.asserts.append((group, message, prop.src_loc))
        self.m.d.comb += prop

    def cover(self, group, cond, message):
        self.m.d.comb += Cover(cond, f"{group}: {message}", src_loc_at=1)


class _Describe:
    def describe(self, src_loc):
        """``"group: message"`` of the assertion at ``src_loc`` (file, line), or None."""
        for group, message, loc in self.asserts:
            if tuple(loc) == tuple(src_loc):
                return f"{group}: {message}"
        return None


class LearnerHarness(_Describe, Elaboratable):
    """Free inputs, assumptions, monitors and assertions around a :class:`~gateware.learn.learner.QLearner`.

    Parameters
    ----------
    props : iterable of str
        Properties of :data:`TOP_PROPERTIES` to assert.
    config : LearnerFormalConfig
        The instance (default :data:`LEARNER_DEFAULT_CONFIG`).
    mutation : str or None
        A key of :data:`~gateware.formal.learner_broken.LEARNER_MUTATIONS` (not one of
        ``update_exact``): the broken variant to build (None: the real learner).
    helpers : bool
        Also assert the helper lemmas the properties need to be k-inductive.
    covers : bool
        Add the non-vacuity ``Cover`` statements of the properties.

    Every input of the learner is an input of the harness (:attr:`inputs`, by
    member path; :meth:`ports`); ``results.ready`` is the consumer's ready.
    """

    def __init__(self, props, config=LEARNER_DEFAULT_CONFIG, mutation=None, helpers=True, covers=False):
        self.props = tuple(learner_property_name(p) for p in props)
        if "update_exact" in self.props:
            raise ValueError("update_exact is a property of QUpdate alone: use QUpdateHarness")
        self.config = config
        self.mutation = learner_mutation_name(mutation)
        self.helpers = helpers
        self.covers = covers
        self.dut = QLearner(config.rows, config.cols, config.n_actions, config.q_bits,
                            episode_bits=config.episode_bits, step_bits=config.step_bits,
                            trace=True, blocks=learner_blocks_for(self.mutation))
        self.inputs = free_inputs(self.dut)
        self.asserts = []

    def ports(self):
        return [Value.cast(sig) for sig in self.inputs.values()]

    def elaborate(self, platform):
        m = Module()
        checks = _Checks(m)
        self.asserts = checks.asserts
        # Elaborated here so that its registers and blocks (the verification hook) exist below.
        m.submodules.dut = Fragment.get(self.dut, platform)
        s = self._assumptions(m, self._drive_inputs(m))
        self._monitors(m, s)
        self._epsilon_monitor(m, s)
        self._saturation_monitor(m, s)
        props = set(self.props)
        for group in TOP_PROPERTIES:        # in this order, whatever the order of ``props``
            if group in props:
                getattr(self, f"_check_{group}")(checks.check, s)
        if self.helpers:
            _helpers(checks.check, props, self.config, self.dut.instances, s.reg, s.sc, s.ec, s.res, s.w,
                     s.w_started, s.n_rec)
        if self.covers:
            self._covers(checks.cover, props, s)
        return m

    def _drive_inputs(self, m):
        """Drive every input of the learner from the harness's free inputs (``results.ready``
        through the ready wire: stuck at 1 for ``ready_ignored``); those by name."""
        dut = self.dut
        inp = {"_".join(path): sig for path, sig in self.inputs.items()}
        for path, sig in self.inputs.items():
            if path != ("results", "ready"):
                target = dut
                for part in path:
                    target = getattr(target, part)
                m.d.comb += target.eq(sig)
        ready = inp["results_ready"]
        if self.mutation == "ready_ignored":
            m.d.comb += dut.results.ready.eq(1)
        else:
            m.d.comb += dut.results.ready.eq(ready)
        return inp

    def _accept_and_latch(self, m, inp, latched):
        """``(accept, w, w_started)``: an accepted start (``start`` while not busy), at which the legal
        configuration is assumed, and the inputs ``latched`` held by the harness from then on (``w``)."""
        cfg = self.config
        accept = Signal()
        m.d.comb += accept.eq(inp["start"] & ~self.dut.busy)
        legal = ((inp["episodes"] >= 1) & (inp["max_steps"] >= 1) & (inp["start_a"] < cfg.rows)
                 & (inp["start_b"] < cfg.cols) & (inp["seed"] != 0))
        m.d.comb += Assume(~accept | legal, "legal configuration at start")
        w = {name: Signal.like(inp[name], name=f"w_{name}") for name in latched}
        w_started = Signal()
        with m.If(accept):
            m.d.sync += [w_started.eq(1)] + [w[name].eq(inp[name]) for name in latched]
        return accept, w, w_started

    def _assumptions(self, m, inp):
        """The legal configuration, assumed at an accepted start, and the run's configuration
        latched by the harness (``s.w``): the namespace ``s`` of the signals the checks use."""
        dut = self.dut
        accept, w, w_started = self._accept_and_latch(
            m, inp, ("episodes", "max_steps", "start_a", "start_b", "mode", "alpha", "gamma", "eps_min", "decay"))
        blk = dut.instances
        return SimpleNamespace(inp=inp, ready=inp["results_ready"], accept=accept, w=w, w_started=w_started,
                               w_learn=~w["mode"], reg=dut.registers, blk=blk, sc=blk["step_counter"],
                               ec=blk["episode_counter"], eps=blk["epsilon_schedule"], qmem=blk["q_memory"],
                               res=dut.results, tr=dut.trace)

    def _monitors(self, m, s):
        """Transfers, last cycle's valid, ready, stall and payload, new records, records counted."""
        eb, res, ready = self.config.episode_bits, s.res, s.ready
        xfer = Signal()                       # a record is transferred to the consumer
        m.d.comb += xfer.eq(res.valid & ready)
        valid_q, dready_q, stall_q = Signal(), Signal(), Signal()
        payload_q = Signal.like(res.payload.as_value())
        m.d.sync += [valid_q.eq(res.valid), dready_q.eq(res.ready), stall_q.eq(res.valid & ~ready),
                     payload_q.eq(res.payload.as_value())]
        new_rec = Signal()                    # a record was loaded at the last edge: an episode ended
        m.d.comb += new_rec.eq(res.valid & (~valid_q | dready_q))

        n_rec = Signal(eb + 2)                # records transferred since the accepted start (saturating)
        with m.If(s.accept):
            m.d.sync += n_rec.eq(0)
        with m.Elif(xfer & (n_rec != (1 << (eb + 2)) - 1)):
            m.d.sync += n_rec.eq(n_rec + 1)
        s.xfer, s.stall_q, s.payload_q, s.new_rec, s.n_rec = xfer, stall_q, payload_q, new_rec, n_rec

    def _epsilon_monitor(self, m, s):
        """e0 of the run, last cycle's threshold, "an episode of a learning run has ended"."""
        w_e0 = Signal(FRACTION_BITS)
        e_prev = Signal(FRACTION_BITS)
        accept_q = Signal()                   # the last edge was an accepted start
        m.d.sync += [e_prev.eq(s.eps.e), accept_q.eq(s.accept)]
        decay_ev = Signal()                   # an episode of a learning run ended at the last edge
        m.d.comb += decay_ev.eq(s.new_rec & s.w_learn)
        ended = Signal()                      # ... at an earlier edge of this run
        with m.If(s.accept):
            m.d.sync += [w_e0.eq(s.inp["eps0"]), ended.eq(0)]
        with m.Else():
            m.d.sync += ended.eq(ended | decay_ev)
        s.w_e0, s.e_prev, s.accept_q, s.decay_ev, s.ended = w_e0, e_prev, accept_q, decay_ev, ended
        s.learned = ended | decay_ev

    def _saturation_monitor(self, m, s):
        """What each lane must satisfy when it writes (the exact update of its operands); whether
        an exact update of this run lay outside W bits."""
        cfg, blk, qmem, tr, w = self.config, s.blk, s.qmem, s.tr, s.w
        late = _lane_conditions(blk["late_update"], qmem.wr_a, tr.a_valid, tr.a_addr, tr.a_entry, w, cfg)
        now = _lane_conditions(blk["now_update"], qmem.wr_b, tr.b_valid, tr.b_addr, tr.b_entry, w, cfg)
        w_sat = Signal()                      # an exact update of this run lay outside W bits
        with m.If(s.accept):
            m.d.sync += w_sat.eq(0)
        with m.Elif(late.fire & late.outside | now.fire & now.outside):
            m.d.sync += w_sat.eq(1)
        s.late, s.now, s.w_sat = late, now, w_sat

    def _check_position(self, check, s):
        cfg, reg, tr = self.config, s.reg, s.tr
        check("position", reg["a"] < cfg.rows, "row register a < rows")
        check("position", reg["b"] < cfg.cols, "column register b < cols")
        check("position", ~tr.valid | ((tr.a < cfg.rows) & (tr.b < cfg.cols)),
              "position after each step inside the grid")

    def _check_step_bound(self, check, s):
        tr, res, w_max = s.tr, s.res, s.w["max_steps"]
        check("step_bound", s.sc.count <= w_max, "step counter <= max_steps")
        check("step_bound", ~tr.valid | ((tr.step >= 1) & (tr.step <= w_max)),
              "step number of each step in 1..max_steps")
        check("step_bound", ~res.valid | ((res.payload.steps >= 1) & (res.payload.steps <= w_max)),
              "record steps in 1..max_steps")

    def _check_record_count(self, check, s):
        check("record_count", s.n_rec <= s.w["episodes"], "records transferred <= episodes")
        check("record_count", ~self.dut.done | (s.n_rec == s.w["episodes"]),
              "records transferred == episodes when done")

    def _check_stream(self, check, s):
        res, n_rec, eb = s.res, s.n_rec, self.config.episode_bits
        check("stream", ~s.stall_q | (res.valid & (res.payload.as_value() == s.payload_q)),
              "valid and payload held while valid & ~ready")
        check("stream", ~s.xfer | ((res.payload.episode == n_rec[:eb]) & (n_rec < s.w["episodes"])),
              "transferred records are episodes 0, 1, 2, ... < episodes, in order")

    def _check_epsilon_floor(self, check, s):
        eps, w_started, learned = s.eps, s.w_started, s.learned
        check("epsilon_floor", ~(w_started & learned) | (eps.e >= s.w["eps_min"]),
              "threshold >= e_min once an episode of a learning run has ended")
        check("epsilon_floor", ~(w_started & ~learned) | (eps.e == s.w_e0),
              "threshold == e0 until then (a whole policy run)")
        check("epsilon_floor", ~(w_started & ~s.accept_q & ~s.decay_ev) | (eps.e == s.e_prev),
              "threshold changes only at the start and when an episode of a learning run ends")

    def _check_saturation(self, check, s):
        late, now = s.late, s.now
        # One check per line: sby names a failed assertion by its source line.
        check("saturation", late.params, "late lane: the run's alpha and gamma")
        check("saturation", now.params, "now lane: the run's alpha and gamma")
        check("saturation", late.one_entry, "late lane: writes exactly its entry")
        check("saturation", now.one_entry, "now lane: writes exactly its entry")
        check("saturation", late.writes_result, "late lane: writes its update's result")
        check("saturation", now.writes_result, "now lane: writes its update's result")
        check("saturation", late.exact, "late lane: its update's result is the clamped exact update")
        check("saturation", now.exact, "now lane: its update's result is the clamped exact update")
        check("saturation", late.flag, "late lane: its update's clamped == exact update outside W bits")
        check("saturation", now.flag, "now lane: its update's clamped == exact update outside W bits")
        check("saturation", self.dut.saturated == s.w_sat, "saturated == an exact update of the run lay outside W bits")

    def _check_lanes_disjoint(self, check, s):
        qmem = s.qmem
        check("lanes_disjoint", ~(s.late.fire & s.now.fire & (qmem.wr_a.addr == qmem.wr_b.addr))
              | ((qmem.wr_a.en & qmem.wr_b.en) == 0),
              "the two lanes never write the same entry in one cycle")

    def _covers(self, cover, props, s):
        """The non-vacuity covers of the selected properties."""
        cfg, tr, res, w, late, now, qmem = self.config, s.tr, s.res, s.w, s.late, s.now, s.qmem
        if "position" in props:
            cover("position", tr.valid & (tr.a == cfg.rows - 1) & (tr.b == cfg.cols - 1),
                  "a step to the last row and column")
        if "step_bound" in props:
            cover("step_bound", s.new_rec & (res.payload.last_tile <= 1) & (w["max_steps"] >= 2),
                  "an episode truncated at max_steps >= 2")
        if "record_count" in props:
            cover("record_count", self.dut.done & s.w_learn & (w["episodes"] >= 2),
                  "done after a learning run of 2 or more episodes")
        if "stream" in props:
            cover("stream", s.stall_q & s.xfer & (res.payload.episode == 1),
                  "record 1 held while not ready, then taken")
        if "epsilon_floor" in props:
            floored = ((s.e_prev * w["decay"]) >> FRACTION_BITS) < w["eps_min"]
            cover("epsilon_floor", s.decay_ev & s.ended & floored & (s.e_prev > w["eps_min"]),
                  "the floor raises a decayed threshold to e_min, after the second episode")
        if "saturation" in props:
            cover("saturation", late.fire & late.outside, "late lane: an update clamped")
            cover("saturation", now.fire & now.outside, "now lane: an update clamped")
        if "lanes_disjoint" in props:
            cover("lanes_disjoint", late.fire & now.fire & (qmem.wr_a.addr == qmem.wr_b.addr),
                  "both lanes write the same row in one cycle")


class _Lane(NamedTuple):
    fire: Value
    outside: Value          # the exact update of the lane's operands lies outside W bits
    params: Value           # the conditions asserted while the lane writes
    one_entry: Value
    writes_result: Value
    exact: Value
    flag: Value


def _lane_conditions(upd, port, fire, addr, entry, w, cfg):
    """The conditions of one update lane (its QUpdate ``upd``, its Q memory write port ``port``,
    and the trace outputs of its write)."""
    n = cfg.n_actions
    raw, outside = exact_update(upd.q_old, upd.m, upd.rho, upd.alpha, upd.gamma, cfg.q_bits)
    writes = 1
    for j in range(n):
        writes = writes & (~port.en[j] | (port.data[j] == upd.new))
    # "data[j] == clamp(raw)" as one condition instead of writes_result and exact takes yices minutes.
    return _Lane(
        fire=fire, outside=outside,
        params=~fire | ((upd.alpha == w["alpha"]) & (upd.gamma == w["gamma"])),
        one_entry=~fire | ((port.addr == addr) & (port.en == (Const(1, n) << entry)[:n])),
        writes_result=~fire | writes,
        exact=~fire | is_clamp(upd.new, raw, cfg.q_bits),
        flag=~fire | (upd.clamped == outside),
    )


def _helpers(check, props, cfg, frag_instances, reg, sc, ec, res, w, w_started, n_rec):
    """Assert the helper lemmas the selected properties need to be k-inductive (facts about the
    reachable states that an arbitrary start state of the induction step may violate)."""
    if props:
        check("helper:config", reg["started"] == w_started, "started register == harness latch")
        check("helper:config", (reg["cfg_episodes"] == w["episodes"]) & (reg["cfg_max_steps"] == w["max_steps"])
              & (reg["cfg_start_a"] == w["start_a"]) & (reg["cfg_start_b"] == w["start_b"])
              & (reg["cfg_mode"] == w["mode"]) & (reg["cfg_alpha"] == w["alpha"])
              & (reg["cfg_gamma"] == w["gamma"]) & (reg["cfg_eps_min"] == w["eps_min"])
              & (reg["cfg_decay"] == w["decay"]),
              "latched configuration == harness latch")
        check("helper:config", (w["start_a"] < cfg.rows) & (w["start_b"] < cfg.cols), "start inside the grid")
        check("helper:config", ~w_started | ((w["episodes"] >= 1) & (w["max_steps"] >= 1)),
              "episodes, max_steps >= 1 once started")
        check("helper:config", ~(reg["running"] | reg["sweeping"] | res.valid) | w_started,
              "running, sweeping, valid only once started")
    if "step_bound" in props:
        check("helper:steps", ~reg["running"] | (sc.count < w["max_steps"]), "running: step counter < max_steps")
        check("helper:steps", reg["running"] | (sc.count == 0), "not running: step counter == 0")
        check("helper:steps", ~reg["bubble"] | (sc.count == 0), "bubble (after an episode's end): step counter == 0")
    if props & {"record_count", "stream"}:
        running, last_done = reg["running"], reg["last_done"]
        check("helper:episodes", w_started | (ec.count == 0), "not started: episode counter == 0")
        check("helper:episodes", ~running | last_done | (ec.count < w["episodes"]),
              "running: episode counter < episodes until the last has ended")
        check("helper:episodes", ~last_done | (ec.count == w["episodes"]), "last_done: episode counter == episodes")
        check("helper:episodes", ~w_started | running | (ec.count == w["episodes"]),
              "finished: episode counter == episodes")
        check("helper:episodes", ~(running & last_done) | reg["bubble"],
              "running after the last episode only for its bubble")
        check("helper:episodes", n_rec + res.valid == ec.count,
              "records transferred + record pending == episodes ended")
        check("helper:episodes", ~res.valid | (res.payload.episode + 1 == ec.count),
              "pending record is the last episode ended")
    if "lanes_disjoint" in props:
        here = Cat(reg["b"], reg["a"])
        check("helper:lanes", ~(~reg["cfg_sarsa"] & reg["l_valid"] & ~reg["bubble"]) | (reg["l_addr"] != here),
              "Q-learning: an update held for the late lane is of another state than the next step's")
    if "epsilon_floor" in props:
        e_next = frag_instances["epsilon_schedule"].e_next  # the schedule's public verification output
        check("helper:epsilon", ~w_started | (e_next >= w["eps_min"]), "schedule's e_next >= e_min once started")
