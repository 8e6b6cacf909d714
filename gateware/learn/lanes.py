"""The learner's two update lanes and the Q memory's writes (docs/spec.md section 9.2 step 5, docs/gateware.md): the late lane finishes the update a step owes with the next cycle's row, the now lane the update of this cycle's step; both write the Q memory, and a read of an entry just written is forwarded, never stalled."""

import enum

from amaranth.hdl import Cat, Const, Mux, Signal, signed


class MKind(enum.IntEnum):
    """Where the late lane takes the bootstrap value m of its update from."""

    MAX = 0      #: the maximum of the row read in the cycle it is applied (Q-learning; the step-limit rule)
    CHOSEN = 1   #: the entry of this cycle's chosen action in the row read (SARSA's pending update)
    ZERO = 2     #: 0 (a terminal update that had to wait a cycle)


class UpdateLanes:
    """The methods of :class:`QLearner` moved here (a mixin: it builds into the same module)."""

    def _late_lane(self, m, e):
        """The late lane: L, with m from this cycle's row; Q[s][c] after its write."""
        w, upd_a, cfg = e.w, e.upd_a, e.cfg
        a_fire = Signal()
        fires = e.step | e.bub | e.draw if e.draw is not None else e.step | e.bub   # a draw: L of the last episode
        m.d.comb += a_fire.eq(e.learn & e.l_valid & fires)
        m_a = Signal(signed(w))
        with m.Switch(e.l_kind):
            with m.Case(MKind.CHOSEN):
                m.d.comb += m_a.eq(e.row_c)
            with m.Case(MKind.ZERO):
                m.d.comb += m_a.eq(0)
            with m.Default():
                m.d.comb += m_a.eq(e.rmax.max)
        m.d.comb += [upd_a.q_old.eq(e.l_q), upd_a.m.eq(m_a), upd_a.rho.eq(e.l_rho),
                     upd_a.alpha.eq(cfg["alpha"]), upd_a.gamma.eq(cfg["gamma"])]
        a_row_s = Signal()               # the late lane writes row s this cycle
        same_a = Signal()                # ... and the entry of the chosen action
        m.d.comb += [a_row_s.eq(a_fire & (e.l_addr == e.s)), same_a.eq(a_row_s & (e.l_entry == e.c))]
        q_c = Signal(signed(w))          # Q[s][c] after the late lane's write
        m.d.comb += q_c.eq(Mux(same_a, upd_a.new, e.row_c))
        e.a_fire, e.a_row_s, e.same_a, e.q_c = a_fire, a_row_s, same_a, q_c

    def _now_lane(self, m, e):
        """This step's update: now (the now lane), or in L (its kind, the row of its m, whether
        a bubble must follow)."""
        s, s2, terminal, cut, bump, start_addr = e.s, e.s2, e.terminal, e.cut, e.blocked, e.start_addr
        b_now = Signal()                 # the now lane applies this step's update
        defer = Signal()                 # this step's update goes into L
        kind = Signal(MKind)
        mrow = Signal(e.mm.addr_bits)
        need_bubble = Signal()
        with m.If(~e.sarsa):
            with m.If(terminal | bump):              # m = 0, or m = max of the row in hand (s' = s)
                m.d.comb += b_now.eq(1)
            with m.Else():                           # m = max Q[s']: the next cycle reads it
                m.d.comb += [defer.eq(1), kind.eq(MKind.MAX), mrow.eq(s2),
                             need_bubble.eq(cut & (s2 != start_addr))]
        with m.Else():
            with m.If(terminal):
                with m.If(e.same_a):                 # its old value is the late lane's result
                    m.d.comb += [defer.eq(1), kind.eq(MKind.ZERO), mrow.eq(s), need_bubble.eq(1)]
                with m.Else():
                    m.d.comb += b_now.eq(1)
            with m.Elif(cut):                        # the step limit: m = max Q[s']
                with m.If(bump & ~e.a_row_s):
                    m.d.comb += b_now.eq(1)
                with m.Elif(bump):                   # the row in hand is being written: read it again
                    m.d.comb += [defer.eq(1), kind.eq(MKind.MAX), mrow.eq(s), need_bubble.eq(1)]
                with m.Else():
                    m.d.comb += [defer.eq(1), kind.eq(MKind.MAX), mrow.eq(s2),
                                 need_bubble.eq(s2 != start_addr)]
            with m.Else():                           # pending: m = Q[s'][c'] at the next step
                m.d.comb += [defer.eq(1), kind.eq(MKind.CHOSEN), mrow.eq(s2)]
        b_fire = Signal()
        m.d.comb += b_fire.eq(e.learn & e.step & b_now)
        go_bubble = Signal()             # the next cycle is a bubble (at the run's end: no next episode to ride on)
        if e.draw is not None:           # exploring starts: the next episode's first draw applies L
            need_bubble = need_bubble & ~e.cfg["random_starts"]
        m.d.comb += go_bubble.eq(e.learn & defer & (need_bubble | (e.ends & e.cmp_last.eq)))
        upd_b = e.upd_b
        m.d.comb += [upd_b.q_old.eq(e.row_c), upd_b.m.eq(Mux(terminal, 0, e.rmax.max)), upd_b.rho.eq(e.rho),
                     upd_b.alpha.eq(e.cfg["alpha"]), upd_b.gamma.eq(e.cfg["gamma"])]
        e.defer, e.kind, e.mrow, e.b_fire, e.go_bubble = defer, kind, mrow, b_fire, go_bubble

    def _q_writes(self, m, e):
        """The Q memory writes: the two lanes, or the host while idle; the sticky saturation."""
        n, qmem, upd_a, upd_b = e.n, e.qmem, e.upd_a, e.upd_b

        def entry_write(port, addr, entry, value):
            return [port.addr.eq(addr), port.en.eq(Const(1, n) << entry),
                    port.data.eq(Cat(*([value] * n)))]

        with m.If(e.a_fire):
            m.d.comb += entry_write(qmem.wr_a, e.l_addr, e.l_entry, upd_a.new)
        with m.Elif(~e.busy):
            m.d.comb += [qmem.wr_a.addr.eq(self.q_wr.addr), qmem.wr_a.data.eq(self.q_wr.data),
                         qmem.wr_a.en.eq(Mux(self.q_wr.en, (1 << n) - 1, 0))]
        with m.If(e.b_fire):
            m.d.comb += entry_write(qmem.wr_b, e.s, e.c, upd_b.new)
        with m.If((e.a_fire & upd_a.clamped) | (e.b_fire & upd_b.clamped)):
            m.d.sync += e.saturated.eq(1)
