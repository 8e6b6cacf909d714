"""The queue of runs of the eight-learner top (docs/spec.md section 9.7): more runs than learners, each
learner draining its bank through the ``tables`` stream when its run is over and taking the next
waiting run on a cleared bank (docs/gateware.md, "A queue of runs"); and where each episode of a run
starts, with exploring starts its draw passes (docs/spec.md sections 9.7 and 11.2); the start and end of a job."""

from amaranth.hdl import Mux, Signal
from amaranth.lib import data

from qaccel.learnconfig import RUN_BITS
from qaccel.prng import AGENT_SEED_XOR, START_DRAWS

from gateware.blocks.start_draw import StartDraw


def table_row_layout(addr_bits, row_layout):
    """The ``tables`` stream's payload: a drained row of a run (docs/spec.md section 9.7)."""
    return data.StructLayout({"run": RUN_BITS, "addr": addr_bits, "saturated": 1, "row": row_layout})


class RunQueue:
    """The queue's part of :class:`gateware.learn.eight.EightLearners`'s ``elaborate`` (a mixin:
    ``self.agents`` learners, ``self.tables`` the stream, ``e`` the elaboration's namespace)."""

    def _tables_output(self, m, e, c2, pos2):
        """The ``tables`` stream: the row of a drain pass, loaded in its stage 2."""
        tables = self.tables
        with m.If(tables.ready):
            m.d.sync += tables.valid.eq(0)
        with m.If(c2["live"] & c2["drain"] & e.busy & e.run):
            m.d.sync += [tables.valid.eq(1), tables.payload.run.eq(c2["job"]), tables.payload.addr.eq(pos2),
                         tables.payload.saturated.eq(e.sat_bits.bit_select(c2["agent"], 1)),
                         tables.payload.row.eq(c2["row"])]

    def _queue_of_runs(self, m, e):
        """The counters of the ring and of the queue of runs. A run starts with job ``next_run``
        seeded agent_seed(seed, next_run) (``mult`` = next_run * 0x9E3779B9)."""
        cfg = e.cfg
        e.fill = Signal(range(self.agents + 1), name="fill")
        e.finished = Signal(range(self.agents + 1), name="finished")
        e.next_run = Signal(RUN_BITS + 1, name="next_run")      # the next run to start
        e.claimed = Signal(RUN_BITS + 1, name="claimed")        # runs started or promised to a draining learner
        e.mult = Signal(32, name="next_seed_xor")
        e.seed_x = Signal(32, name="next_seed")
        m.d.comb += e.seed_x.eq(cfg["seed"] ^ e.mult)
        e.runs = Signal(RUN_BITS + 1, name="runs_total")
        e.queue = Signal(name="queue")      # more runs than learners: every run's bank is drained
        m.d.comb += [e.runs.eq(Mux(cfg["runs"] < self.agents, self.agents, cfg["runs"])), e.queue.eq(cfg["runs"] > self.agents)]

    def _ring_back(self, m, e):
        """The ring back into stage 0 (the learner's next pass, its drain, its next run), or a
        fresh learner while the ring fills; the sticky saturation bits."""
        c_in, c7, live, fill, finished = e.p[0], e.p[7], e.live, e.fill, e.finished
        last_end = e.end & c7["last"]
        done_now = Mux(e.sarsa, live & c7["bub"] & c7["owing"], last_end)   # the learner's run is over
        last_cell = (c7["a"] == self.rows - 1) & (c7["b"] == self.cols - 1)
        with m.If(e.run & e.busy):
            with m.If(fill != self.agents):
                m.d.sync += [fill.eq(fill + 1), c_in["agent"].eq(self._slot_agent(fill))]
                m.d.sync += self._begin_run(e)
            with m.Else():
                m.d.sync += [c_in[k].eq(c7[k]) for k in e.ctx_fields]     # a bubble changes only the owed update
                m.d.sync += c_in["u_valid"].eq(0)
                with m.If(e.step):
                    m.d.sync += self._next_step(e, last_end)
                if self.with_random_starts:
                    self._draw_back(m, e)
                with m.If(done_now & e.queue):
                    # The run is over: drain the bank from cell (0, 0), clearing it if a run waits.
                    m.d.sync += [c_in["drain"].eq(1), c_in["a"].eq(0), c_in["b"].eq(0), c_in["u_valid"].eq(0),
                                 c_in["refill"].eq(e.claimed < e.runs)]
                    with m.If(e.claimed < e.runs):
                        m.d.sync += e.claimed.eq(e.claimed + 1)
                with m.Elif(done_now):
                    m.d.sync += [c_in["live"].eq(0), finished.eq(finished + 1)]
                with m.Elif(live & c7["drain"]):
                    with m.If(~last_cell):
                        m.d.sync += [c_in["a"].eq(Mux(c7["b"] == self.cols - 1, c7["a"] + 1, c7["a"])),
                                     c_in["b"].eq(Mux(c7["b"] == self.cols - 1, 0, c7["b"] + 1))]
                    with m.Elif(c7["refill"]):
                        m.d.sync += self._begin_run(e)
                        m.d.sync += e.sat_bits.bit_select(c7["agent"], 1).eq(0)
                    with m.Else():
                        m.d.sync += [c_in["live"].eq(0), finished.eq(finished + 1)]
                with m.Elif(~live):
                    m.d.sync += c_in["live"].eq(0)
            with m.If(e.writes & e.clamped):
                m.d.sync += e.sat_bits.bit_select(c7["agent"], 1).eq(1)

    def _begin_run(self, e):
        """Statements that put the next run into P0 (its seed, the start, e0; with exploring starts on,
        its first pass is a draw)."""
        c_in, cfg = e.p[0], e.cfg
        common = [c_in["live"].eq(1), c_in["job"].eq(e.next_run), c_in["drain"].eq(0), c_in["refill"].eq(0),
                  c_in["steps"].eq(0), c_in["ep"].eq(0), c_in["u_valid"].eq(0), c_in["owing"].eq(0)]
        if self.run_settings is not None:     # the run's own word (docs/spec.md 9.7, per-run settings)
            return common + self._settings_begin(e) + [e.next_run.eq(self._run_after(e.next_run)),
                                                       *self._episode_draws(e, 1, word=e.word)]
        return [*common[:4], c_in["a"].eq(cfg["start_a"]), c_in["b"].eq(cfg["start_b"]), *common[4:],
                c_in["x"].eq(Mux(e.seed_x == 0, e.mult, e.seed_x)), c_in["e"].eq(cfg["eps0"]),
                e.next_run.eq(self._run_after(e.next_run)), e.mult.eq(e.mult + AGENT_SEED_XOR),
                *self._episode_draws(e, 1)]

    def _episode_draws(self, e, begins, c=None, word=None):
        """Statements that make the learner's next pass the first draw of an episode's start when
        ``begins`` and exploring starts are on (none without ``random_starts``): the job's input, or
        with per-run settings the run's, from its context ``c`` or, as the run starts, its ``word``."""
        if not self.with_random_starts:
            return []
        on = e.cfg["random_starts"]
        if self.run_settings is not None:
            on = word["random_starts"] if word is not None else c["s_random_starts"]
        return [e.p[0]["drawing"].eq(begins & on), e.p[0]["draws"].eq(0)]

    def _draw_cell(self, m, e, c1):
        """Stage 1 of a draw pass: the cell (a, b) named by the PRNG state just advanced in stage 0
        (:class:`StartDraw`) becomes the position, whose tile stage 2 reads and stage 3 tests."""
        m.submodules.start_draw = draw = StartDraw(self.rows, self.cols)
        m.d.comb += draw.r.eq(c1["x"])
        with m.If(e.run & c1["drawing"]):
            m.d.sync += [e.p[2]["a"].eq(draw.a), e.p[2]["b"].eq(draw.b)]

    def _draw_back(self, m, e):
        """The ring back after a draw pass: a free cell starts the episode there (the position holds
        it); otherwise the next pass draws again, after the 16th draw the episode starts at the
        fallback cell ``start_a``/``start_b`` (docs/spec.md section 11.2)."""
        c_in, c7 = e.p[0], e.p[7]
        with m.If(e.live & c7["drawing"]):
            with m.If(c7["free"]):
                m.d.sync += c_in["drawing"].eq(0)
            with m.Elif(c7["draws"] == START_DRAWS - 1):
                m.d.sync += [c_in["drawing"].eq(0), c_in["a"].eq(self._setting(e, c7, "start_a")),
                             c_in["b"].eq(self._setting(e, c7, "start_b"))]
            with m.Else():
                m.d.sync += c_in["draws"].eq(c7["draws"] + 1)

    def _finish(self, m, e):
        """The end of a job, the start of one, the status outputs and the ``registers`` hook."""
        busy = e.busy
        with m.If(busy & (e.finished == self.agents) & ~self.results.valid & ~self.tables.valid):
            m.d.sync += busy.eq(0)
        with m.If(e.accept):
            m.d.sync += [busy.eq(1), e.started.eq(1), e.fill.eq(0), e.finished.eq(0), e.sat_bits.eq(0),
                         self.results.valid.eq(0), self.tables.valid.eq(0), e.next_run.eq(0), e.mult.eq(0),
                         e.claimed.eq(self.agents)]
        m.d.comb += [self.busy.eq(busy), self.done.eq(e.started & ~busy), self.wr_ignored.eq(e.wr_ignored),
                     self.saturated.eq(e.sat_bits)]
        # verification hook: the ring's registers and counters, for gateware/formal/eight_harness.py
        self.registers = {"stages": e.p, "fill": e.fill, "finished": e.finished, "run": e.run, "cfg": e.cfg,
                          "write_enable": e.writes & e.run, "write_agent": e.p[7]["agent"]}
