"""The formal harness of the eight-learner top :class:`gateware.learn.eight.EightLearners`.

For formal verification only; the runner is :func:`qaccel.flow.formal.prove_eight` (bounded model
checking from reset); see docs/formal.md, "The eight-learner top".

What is checked
---------------
``ring``
    Once the ring is full, its eight stage registers hold eight different learners, in ring
    order (stage i holds the learner of stage 0 minus i, mod 8): a learner's next pass
    starts only after its pass left stage 7, where its update is written -- the reason no
    learner ever reads a value still in flight.
``own_bank``
    Every write of the learners goes into the bank of the learner in stage 7, one entry (a
    drain pass between two runs of a queue clears a whole row).
``position``
    Every stage's position, and every target computed, lies inside the grid.
``step_bound``
    Every running learner's step count is below ``max_steps`` before its step; every record's
    ``steps`` is in 1..max_steps.
``records``
    The records of each of runs 0 to 7 come in episode order 0, 1, ... below ``episodes``;
    when ``done``, each of them has delivered exactly ``episodes`` records.
``stream``
    No record and no drained table row is lost or changed under back-pressure: after a cycle
    with ``valid & ~ready`` on ``results`` or ``tables``, ``valid`` is still 1 and the payload
    unchanged.
``epsilon_floor``
    A running learner's threshold is ``e0`` until its first episode ends and at least
    ``e_min`` after.

Assumptions: only at an accepted ``start``: ``episodes >= 1``, ``max_steps >= 1``, the start
inside the grid, ``seed != 0``. Every other input is free in every cycle (``sarsa``, the
hyperparameters, rewards, ``slippery``, ``ready``, both host write ports -- so at a start the
map and the eight tables are arbitrary -- and the read-back address).
"""

from dataclasses import dataclass
from types import SimpleNamespace

from amaranth.hdl import Assert, Assume, Cat, Cover, Elaboratable, Fragment, Module, Signal, Value

from gateware.learn.eight import AGENTS
from .eight_broken import eight_class, eight_mutation_name
from .learner_harness import _Describe, free_inputs

__all__ = ["EIGHT_PROPERTIES", "EIGHT_DEFAULT_MUTATION", "EightFormalConfig", "EIGHT_DEFAULT_CONFIG",
           "EightHarness"]

EIGHT_PROPERTIES = ("ring", "own_bank", "position", "step_bound", "records", "stream", "epsilon_floor")
#: The broken variant (:data:`gateware.formal.eight_broken.EIGHT_MUTATIONS`) each property must refute.
EIGHT_DEFAULT_MUTATION = {"ring": "agent_reused", "own_bank": "other_bank", "position": "bump_ignored",
                          "step_bound": "limit_late", "records": "run_reused", "stream": "stall_ignored",
                          "epsilon_floor": "floor_missing"}


@dataclass(frozen=True)
class EightFormalConfig:
    """The instance a check is about: ``rows`` x ``cols`` grid, ``n_actions``, W = ``q_bits``,
    the counter widths. The default is the smallest that still has a bump and a step limit above
    one: bounded model checking of eight learners with their multipliers is costly."""

    rows: int = 1
    cols: int = 2
    n_actions: int = 4
    q_bits: int = 2
    episode_bits: int = 2
    step_bits: int = 2

    @property
    def name(self):
        return f"{self.rows}x{self.cols}_a{self.n_actions}_w{self.q_bits}_e{self.episode_bits}_s{self.step_bits}"


EIGHT_DEFAULT_CONFIG = EightFormalConfig()


class EightHarness(_Describe, Elaboratable):
    """Free inputs, assumptions, monitors and assertions around an :class:`EightLearners`.

    ``props`` names of :data:`EIGHT_PROPERTIES`; ``mutation`` a name of
    :data:`gateware.formal.eight_broken.EIGHT_MUTATIONS` or None (the broken class is built in
    place of the real one); ``covers`` adds the non-vacuity covers. ``asserts`` lists (group,
    message, src_loc) after elaboration, for :meth:`describe`.
    """

    def __init__(self, props, config=EIGHT_DEFAULT_CONFIG, mutation=None, covers=False):
        for p in props:
            if p not in EIGHT_PROPERTIES:
                raise ValueError(f"unknown property {p!r}; expected one of {', '.join(EIGHT_PROPERTIES)}")
        self.props, self.config, self.covers = tuple(props), config, covers
        self.mutation = eight_mutation_name(mutation)
        self.dut = eight_class(self.mutation)(config.rows, config.cols, config.n_actions, config.q_bits,
                                              episode_bits=config.episode_bits, step_bits=config.step_bits)
        self.inputs = free_inputs(self.dut)
        self.asserts = []

    def ports(self):
        return [Value.cast(sig) for sig in self.inputs.values()]

    def elaborate(self, platform):
        m = Module()
        m.submodules.dut = Fragment.get(self.dut, platform)
        s = self._assumptions(m, self._drive_inputs(m))
        self._monitors(m, s)
        for group in EIGHT_PROPERTIES:      # in this order, whatever the order of ``props``
            if group in self.props:
                getattr(self, f"_check_{group}")(m, s)
        if self.covers:
            self._covers(m, s)
        return m

    def _check(self, m, group, cond, message):
        """Assert ``cond``; its source location (which sby reports) is the line of the call."""
        prop = Assert(cond, f"{group}: {message}", src_loc_at=1)
        self.asserts.append((group, message, prop.src_loc))
        m.d.comb += prop

    def _drive_inputs(self, m):
        """Drive every input of the learner from the harness's free inputs; those by name."""
        inp = {"_".join(path): sig for path, sig in self.inputs.items()}
        for path, sig in self.inputs.items():
            target = self.dut
            for part in path:
                target = getattr(target, part)
            m.d.comb += target.eq(sig)
        return inp

    def _assumptions(self, m, inp):
        """The legal configuration, assumed at an accepted start, and the harness's latch of it
        (``s.w``): the namespace ``s`` of the signals the checks use."""
        cfg, dut = self.config, self.dut
        accept = Signal()
        m.d.comb += accept.eq(inp["start"] & ~dut.busy)
        legal = ((inp["episodes"] >= 1) & (inp["max_steps"] >= 1) & (inp["start_a"] < cfg.rows)
                 & (inp["start_b"] < cfg.cols) & (inp["seed"] != 0))
        m.d.comb += Assume(~accept | legal, "legal configuration at start")
        latched = ("episodes", "max_steps", "eps0", "eps_min")
        w = {name: Signal.like(inp[name], name=f"w_{name}") for name in latched}
        started = Signal()
        with m.If(accept):
            m.d.sync += [started.eq(1)] + [w[name].eq(inp[name]) for name in latched]
        reg = dut.registers
        return SimpleNamespace(inp=inp, accept=accept, w=w, started=started, stages=reg["stages"],
                               fill=reg["fill"], res=dut.results, tab=dut.tables)

    def _monitors(self, m, s):
        """Transfers, last cycle's stalls and payloads, the records counted per run."""
        eb, res, tab, accept = self.config.episode_bits, s.res, s.tab, s.accept
        ready = s.inp["results_ready"]
        xfer = Signal()
        m.d.comb += xfer.eq(res.valid & ready)
        stall_q = Signal()
        payload_q = Signal.like(res.payload.as_value())
        m.d.sync += [stall_q.eq(res.valid & ~ready), payload_q.eq(res.payload.as_value())]
        t_stall_q = Signal()
        t_payload_q = Signal.like(tab.payload.as_value())
        m.d.sync += [t_stall_q.eq(tab.valid & ~s.inp["tables_ready"]), t_payload_q.eq(tab.payload.as_value())]
        count = [Signal(eb + 1, name=f"records_{k}") for k in range(AGENTS)]   # records per learner
        agent = res.payload.agent
        for k in range(AGENTS):
            with m.If(accept):
                m.d.sync += count[k].eq(0)
            with m.Elif(xfer & (agent == k) & (count[k] != (1 << (eb + 1)) - 1)):
                m.d.sync += count[k].eq(count[k] + 1)
        this_count = Signal(eb + 1)
        for k in range(AGENTS):
            with m.If(agent == k):
                m.d.comb += this_count.eq(count[k])
        s.xfer, s.stall_q, s.payload_q, s.t_stall_q, s.t_payload_q = xfer, stall_q, payload_q, t_stall_q, t_payload_q
        s.count, s.agent, s.this_count = count, agent, this_count
        s.full = s.started & self.dut.busy & (s.fill == AGENTS)

    def _inside(self, addr):
        """The cell address ``addr`` lies inside the grid."""
        cfg, mm = self.config, self.dut.memmap
        return (addr[mm.col_bits:] < cfg.rows) & (addr[:mm.col_bits] < cfg.cols)

    def _check_ring(self, m, s):
        for i in range(1, 8):
            self._check(m, "ring", ~s.full | (s.stages[i]["agent"] == (s.stages[0]["agent"] - i)[:3]),
                        f"stage {i} holds the learner of stage 0 minus {i}")

    def _check_own_bank(self, m, s):
        dut = self.dut
        wr = dut.q_write
        en = wr.en
        self._check(m, "own_bank", ~(dut.busy & (en != 0))
                    | (wr.addr[dut.memmap.addr_bits:] == dut.registers["write_agent"]),
                    "a learner's write goes into its own bank")
        self._check(m, "own_bank", ~dut.busy | ((en & (en - 1))[:self.config.n_actions] == 0) | s.stages[7]["drain"],
                    "one entry per write (a drain pass clears a whole row)")

    def _check_position(self, m, s):
        cfg, started, stages = self.config, s.started, s.stages
        for i, st in enumerate(stages):
            self._check(m, "position", ~started | ((st["a"] < cfg.rows) & (st["b"] < cfg.cols)),
                        f"stage {i} position inside the grid")
            if "target" in st:
                self._check(m, "position", ~(started & st["live"]) | self._inside(st["target"]),
                            f"stage {i} target inside the grid")
        for i in (1, 2):
            for code in range(cfg.n_actions):
                self._check(m, "position", ~(started & stages[i]["live"]) | self._inside(stages[i][f"t{code}"]),
                            f"stage {i} target of action {code} inside the grid")

    def _check_step_bound(self, m, s):
        started, res, w_max = s.started, s.res, s.w["max_steps"]
        for i, st in enumerate(s.stages):
            self._check(m, "step_bound", ~(started & self.dut.busy & st["live"]) | (st["steps"] < w_max),
                        f"stage {i}: steps before the step < max_steps")
        self._check(m, "step_bound", ~(started & res.valid) | ((res.payload.steps >= 1)
                                                               & (res.payload.steps <= w_max)),
                    "record steps in 1..max_steps")

    def _check_records(self, m, s):
        eb, res, w_episodes = self.config.episode_bits, s.res, s.w["episodes"]
        self._check(m, "records", ~s.xfer | (s.agent >= AGENTS)
                    | ((res.payload.episode == s.this_count[:eb]) & (s.this_count < w_episodes)),
                    "the records of each of runs 0 to 7 are its episodes 0, 1, ... < episodes, in order")
        self._check(m, "records", ~(s.started & self.dut.done)
                    | Cat(*[s.count[k] == w_episodes for k in range(AGENTS)]).all(),
                    "when done, every learner delivered exactly episodes records")

    def _check_stream(self, m, s):
        res, tab = s.res, s.tab
        self._check(m, "stream", ~s.stall_q | (res.valid & (res.payload.as_value() == s.payload_q)),
                    "valid and payload held while valid & ~ready")
        self._check(m, "stream", ~s.t_stall_q | (tab.valid & (tab.payload.as_value() == s.t_payload_q)),
                    "tables: valid and row held while valid & ~ready")

    def _check_epsilon_floor(self, m, s):
        for i, st in enumerate(s.stages):
            self._check(m, "epsilon_floor", ~(s.full & st["live"] & (st["ep"] == 0)) | (st["e"] == s.w["eps0"]),
                        f"stage {i}: e == e0 in the first episode")
            self._check(m, "epsilon_floor", ~(s.full & st["live"] & (st["ep"] != 0)) | (st["e"] >= s.w["eps_min"]),
                        f"stage {i}: e >= e_min after the first episode")

    def _covers(self, m, s):
        """The non-vacuity covers."""
        w, st0 = s.w, s.stages[0]
        m.d.comb += [
            Cover(s.started & self.dut.done, "a run done"),
            Cover(s.xfer & (s.res.payload.steps == w["max_steps"]) & (w["max_steps"] >= 2),
                  "a record cut by the limit"),
            Cover(s.full & st0["live"] & (st0["ep"] != 0) & (st0["e"] != w["eps0"]), "a decayed threshold"),
            Cover(s.stall_q & s.started, "a stalled record"),
        ]
