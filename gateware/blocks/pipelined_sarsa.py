"""SARSA in the pipelined learner (docs/spec.md 9.9, "SARSA"; section 9.2): the interlock and the
bootstrap value of :class:`gateware.learn.pipelined.PipelinedLearner` with ``sarsa`` (its namespace ``e``).
Here rather than beside ``pipelined_walls`` because ``gateware/learn`` holds its 20 modules.

Exact mode only (the design ignores ``lagged``). Update k of a step that is neither terminal nor cut by
the step limit is *pending*: its m is Q[s'][c'] of step k + 1, read from the row step k + 1 chooses from
(before update k), so P1 moves on exactly in the cycle step k + 1 is taken, its m that row's entry at the
step's choice. Hence the rules:

- a step waits while an update of its row is in P2 .. PS, or in P1 unless P1's update is pending (that
  is its own predecessor's: its row must not have it, and has every older one);
- P1 waits while a later stage holds an update of the same entry (s, c) (only its predecessor can, after
  a bump), and takes that update's value as its Q[s][c] at the write, so Q[s][c] includes update k - 1;
  while it waits, the next step waits too;
- a step cut by the step limit takes m, the landing row's maximum, from the RAM once no older update of
  that row is in flight (the single-port form: not in a port cycle), also after a bump (the row in hand
  would lack update k - 1); a terminal step takes m = 0 at once.
"""

from amaranth.hdl import Cat, Mux, Signal


def sarsa_hazard(m, e):
    """The step's hazard (a Value): an update of its row in P2 .. PS, or in P1 unless P1's update is
    pending; also adds ``e.pending`` (P1 holds a pending update) to the learner's namespace ``e``."""
    p1 = e.p[0]
    e.pending = Signal(name="sarsa_pending")
    m.d.comb += e.pending.eq(p1.valid & ~e.terminal & ~e.last_cut)
    return Cat(p1.valid & (p1.s == e.s) & ~e.pending, *[st.valid & (st.s == e.s) for st in e.p[1:]]).any()


def sarsa_p1_ready(m, e, step_ok, landing_clean):
    """P1 has its m (a Value) and may move on: never while a later stage holds its entry; terminal at
    once; cut when ``landing_clean`` (no older update of the landing row in flight) and the row is read;
    pending when ``step_ok`` (the next step is taken in this cycle); never in a wall cycle."""
    p1 = e.p[0]
    same_entry = Signal(name="sarsa_same_entry")
    m.d.comb += same_entry.eq(Cat(*[st.valid & (st.s == p1.s) & (st.c == p1.c) for st in e.p[1:]]).any())
    row_read = landing_clean if e.row_ok is None else landing_clean & e.row_ok
    ready = ~same_entry & Mux(e.terminal, 1, Mux(e.last_cut, row_read, step_ok))
    return ready if e.wall is None else ready & ~e.wall


def sarsa_bootstrap(e):
    """P1's m (a Value): 0 on a terminal tile, the landing row's maximum when cut by the step limit,
    otherwise (pending) the entry of the step taken now at its choice."""
    return Mux(e.terminal, 0, Mux(e.last_cut, e.bmax.max, e.q_c))


def drive_sarsa(m, e):
    """After the learner's own logic: P1's Q[s][c] takes the value written into its entry while it waits
    (its predecessor's, same entry), and ``lagged`` stays 0 (SARSA is exact only)."""
    p1, last = e.p[0], e.p[-1]
    with m.If(e.write & p1.valid & ~e.take & (last.s == p1.s) & (last.c == p1.c)):
        m.d.sync += p1.q.eq(e.new)
    m.d.sync += e.cfg["lagged"].eq(0)
