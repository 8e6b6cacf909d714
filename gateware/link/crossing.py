"""LinkCrossing: the accelerator's ports carried between the host link's clock domain and its own.

On a board the UART and the host link (:class:`gateware.link.host_link.HostLink`) run
in the ``link`` domain, at the board's oscillator, and the accelerator in
``sync``, at the PLL's clock (docs/board.md, "Two clocks"). The two are
asynchronous; every signal that passes between them goes through
``amaranth.lib.cdc.FFSynchronizer`` (two flip-flops) or is held still by a
handshake while the other side reads it:

- **exchanges** (link to accelerator): a write port's ``en``, ``start``, or
  ``exchange`` toggles a request; the accelerator's side pulses the write
  ports and ``start`` that asked for one cycle (addresses and data are the
  link's registers, held by the link until ``waiting`` falls) and toggles the
  acknowledgement -- for ``start`` or ``exchange`` only after taking a
  snapshot of its state three cycles later: ``busy`` (or a record not yet
  handed to the link), ``done`` (and every record handed over), ``wr_ignored``,
  ``saturated``, the cycle count (which counts until the last record is handed
  over), the read ports' words; the link's side copies the snapshot into its
  own registers when the acknowledgement arrives;
- **records** (accelerator to link): a one-record register with a
  request/acknowledge toggle pair; the accelerator's ``results.ready`` is
  "that register is empty", registered;
- **the run configuration**: the link's registers, wired straight through.
  The link changes them only while the accelerator is idle (a CONFIG while
  busy is refused), and a ``start`` reaches the accelerator at least two of
  its cycles after the configuration last changed.

Parameters
----------
accel : an inference top or :class:`gateware.learn.learner.QLearner`
    Only its signature is used (:func:`gateware.link.target.target_of`).
link_domain : str
    The host link's domain (the accelerator is in ``sync``).

Members
-------
host : ``Out(accel.signature)``, in ``link_domain``
    The accelerator as the host link sees it: connect ``wiring.connect(m, link.acc, crossing.host)``.
    ``busy``, ``done``, ``wr_ignored``, ``saturated`` and the read ports' ``data`` are the last
    snapshot's; ``results`` the records, in order.
core : ``In(accel.signature)``, in ``sync``
    Connect to the accelerator: ``wiring.connect(m, crossing.core, accel)``.
exchange : ``In(1)``, link
    Ask for a snapshot (with nothing written or started).
waiting : ``Out(1)``, link
    An exchange is in flight: the link must hold its write ports' address and data
    and ask nothing more until it falls (a request while ``waiting`` is lost).
cycles : ``Out(32)``, link
    The last snapshot's cycle count (docs/spec.md section 8.2: from the cycle ``start``
    is pulsed to the first with ``done``, counted in the accelerator's cycles).

Timing: an exchange takes 1 link cycle to send, 2-3 accelerator cycles to arrive, 1 to be
carried out (a write) or 4 (a snapshot), 3-4 link cycles back and copied: ``waiting`` is 1 for
at most 5 link + 7 accelerator cycles. A record takes 2-3 cycles of the other side each way.
"""

from amaranth.hdl import Cat, Module, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.cdc import FFSynchronizer
from amaranth.lib.wiring import In, Out

from gateware.link.target import target_of
from gateware.blocks.wide_counter import WideCounter

__all__ = ["LinkCrossing"]


class LinkCrossing(wiring.Component):
    def __init__(self, accel, link_domain="link"):
        self.target = target_of(accel)
        self.link_domain = link_domain
        super().__init__({"host": Out(accel.signature), "core": In(accel.signature),
                          "exchange": In(1), "waiting": Out(1), "cycles": Out(32)})

    def elaborate(self, platform):
        m = Module()
        link = m.d[self.link_domain]
        host, core, tgt = self.host, self.core, self.target

        def sync_to(domain, signal, name):
            out = Signal.like(signal, name=name)
            m.submodules[name] = FFSynchronizer(signal, out, o_domain=domain)
            return out

        # --- the run configuration: the link's registers, quasi-static -------------------
        m.d.comb += [getattr(core, name).eq(getattr(host, name)) for name, _ in tgt.fields]

        # --- exchanges: a request toggle to the accelerator, an acknowledgement back ------
        req_t, done_t = Signal(), Signal()          # link: requests sent, acknowledgements taken
        ack_t, seen = Signal(), Signal()            # accelerator: requests carried out, taken
        ack_s = sync_to(self.link_domain, ack_t, "ack_sync")
        req_s = sync_to("sync", req_t, "req_sync")
        writes = [name for _, name, _ in tgt.writes]
        asked = {name: Signal(name=f"asked_{name}") for name in writes + ["start"]}   # link: what it carries
        snapshot = Signal()                         # link: the request wants a snapshot (not a write alone)
        waiting = Signal()
        m.d.comb += [waiting.eq(req_t != done_t), self.waiting.eq(waiting)]
        ask = Cat(self.exchange, host.start, *(Value.cast(getattr(host, n).en).any() for n in writes)).any()
        with m.If(ask & ~waiting):
            link += [req_t.eq(~req_t), asked["start"].eq(host.start), snapshot.eq(self.exchange | host.start)]
            link += [asked[n].eq(Value.cast(getattr(host, n).en).any()) for n in writes]

        pulse = {name: Signal(name=f"pulse_{name}") for name in asked}   # accelerator: one cycle each
        m.d.sync += [p.eq(0) for p in pulse.values()]
        m.d.comb += core.start.eq(pulse["start"])
        for name in writes:
            hp, cp = getattr(host, name), getattr(core, name)
            m.d.comb += [cp.addr.eq(hp.addr), cp.data.eq(hp.data), cp.en.eq(pulse[name].replicate(len(cp.en)))]
        for _, name, _ in tgt.reads:
            hp, cp = getattr(host, name), getattr(core, name)
            m.d.comb += [cp.addr.eq(hp.addr), cp.en.eq(1)]

        # the records: one register, filled when empty, handed over by a toggle pair
        hold = Signal.like(core.results.payload)
        rec_t, rec_ack_t = Signal(), Signal()       # accelerator: records held; link: records taken
        rec_ack_s = sync_to("sync", rec_ack_t, "rec_ack_sync")
        rec_s = sync_to(self.link_domain, rec_t, "rec_sync")
        hold_full = Signal()

        # the cycle count (docs/spec.md 8.2), next to the accelerator: it follows busy a cycle late,
        # busy counting a record still in the crossing (the run is done when the link has them all)
        m.submodules.cycles = counter = WideCounter(32, restart_value=1, low_bits=8)
        busy_d = Signal()
        m.d.sync += busy_d.eq(core.busy | hold_full)
        m.d.comb += [counter.restart.eq(core.start), counter.inc.eq(busy_d)]
        ready = Signal()            # results.ready, a register (it reaches deep into the accelerator):
        taken = Signal()            # "empty and not being filled" a cycle late, which is safe
        m.d.comb += [hold_full.eq(rec_t != rec_ack_s), core.results.ready.eq(ready),
                     taken.eq(core.results.valid & ready)]
        m.d.sync += ready.eq(~hold_full & ~taken)
        with m.If(taken):
            m.d.sync += [hold.eq(core.results.payload), rec_t.eq(~rec_t)]
        m.d.comb += [host.results.valid.eq(rec_s != rec_ack_t), host.results.payload.eq(hold)]
        with m.If(host.results.valid & host.results.ready):
            link += rec_ack_t.eq(~rec_ack_t)

        # the snapshot: what the link sees of the accelerator, taken 3 cycles after the pulses
        flags = [("busy", core.busy | core.results.valid | hold_full), ("done", core.done & ~hold_full),
                 ("wr_ignored", core.wr_ignored)]
        if tgt.saturated:
            flags.append(("saturated", core.saturated))
        words = [(name, Value.cast(getattr(core, name).data)) for _, name, _ in tgt.reads]
        snap = {name: Signal(len(v), name=f"snap_{name}") for name, v in flags + words}
        snap_cycles = Signal(32)
        phase = Signal(range(5))
        with m.If(phase == 0):
            with m.If(req_s != seen):
                m.d.sync += [seen.eq(req_s), phase.eq(1)] + [pulse[n].eq(asked[n]) for n in asked]
        with m.Elif((phase == 1) & ~snapshot):      # a write: done with its pulse
            m.d.sync += [phase.eq(0), ack_t.eq(seen)]
        with m.Else():
            m.d.sync += phase.eq(phase + 1)
            with m.If(phase == 4):
                m.d.sync += [phase.eq(0), ack_t.eq(seen), snap_cycles.eq(counter.value)]
                m.d.sync += [snap[name].eq(v) for name, v in flags + words]

        view = {name: Signal(len(s), name=f"view_{name}") for name, s in snap.items()}
        view_cycles = Signal(32)
        with m.If(ack_s != done_t):                 # the snapshot is still: copy it
            link += [done_t.eq(ack_s), view_cycles.eq(snap_cycles)]
            link += [view[name].eq(s) for name, s in snap.items()]
        m.d.comb += [getattr(host, name).eq(view[name]) for name, _ in flags]
        m.d.comb += [getattr(host, name).data.eq(view[name]) for name, _ in words]
        m.d.comb += self.cycles.eq(view_cycles)
        return m
