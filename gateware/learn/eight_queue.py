"""The queue of runs of the eight-learner top (docs/spec.md section 9.7): more runs than learners, each
learner draining its bank through the ``tables`` stream when its run is over and taking the next
waiting run on a cleared bank (docs/gateware.md, "A queue of runs")."""

from amaranth.hdl import Mux, Signal
from amaranth.lib import data

from qaccel.learnconfig import RUN_BITS
from qaccel.prng import AGENT_SEED_XOR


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

    def _begin_run(self, e):
        """Statements that put the next run into P0 (its seed, the start, e0)."""
        c_in, cfg = e.p[0], e.cfg
        return [c_in["live"].eq(1), c_in["job"].eq(e.next_run), c_in["drain"].eq(0), c_in["refill"].eq(0),
                c_in["a"].eq(cfg["start_a"]), c_in["b"].eq(cfg["start_b"]),
                c_in["steps"].eq(0), c_in["ep"].eq(0), c_in["u_valid"].eq(0), c_in["owing"].eq(0),
                c_in["x"].eq(Mux(e.seed_x == 0, e.mult, e.seed_x)), c_in["e"].eq(cfg["eps0"]),
                e.next_run.eq(self._run_after(e.next_run)), e.mult.eq(e.mult + AGENT_SEED_XOR)]
