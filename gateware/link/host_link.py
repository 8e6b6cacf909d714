"""HostLink: the protocol engine between the UART and the accelerator (docs/uart.md).

It receives command frames (:class:`gateware.link.frames.FrameReceiver`), executes
them on an inference top (:class:`gateware.tops.thesis.QAccelerator` and its pipelined
and two-agent forms) or the on-chip learner (:class:`gateware.learn.learner.QLearner`)
through the core's own ports (the memories' write and read ports, the run
configuration, ``start``, ``results``, ``busy``/``done``/``wr_ignored``; which
ones: :func:`gateware.link.target.target_of`), and sends one reply frame per
command and one record frame per episode (:class:`gateware.link.frames.FrameSender`).

Every path is kept short for the iCE40 (docs/board.md): the command is decoded
into registers, each verdict is registered before it is acted on, replies and
records go out of shift registers, and the accelerator's ``results.ready`` and
the write ports are driven from registers.
"""


from amaranth.hdl import Cat, Const, Module, Mux, Signal
from amaranth.lib import stream, wiring
from amaranth.lib.wiring import In, Out

from gateware.link.frames import FrameReceiver, FrameSender
from gateware.link.host_link_states import _EngineStates
from gateware.link.replies import (CONFIG_BYTES, PROTOCOL_VERSION, STATUS_BYTES, Reply, _Reply, info_payload,
                                   record_bytes)
from gateware.link.target import CONFIG_FIELDS, NONZERO, Command, target_of, word_bytes
from gateware.blocks.wide_counter import WideCounter

__all__ = ["HostLink", "Command", "Reply", "CONFIG_FIELDS", "CONFIG_BYTES", "STATUS_BYTES", "PROTOCOL_VERSION",
           "word_bytes", "info_payload", "record_bytes"]

class HostLink(wiring.Component):
    """Executes host commands on an inference top or the learner and streams its records.

    Parameters
    ----------
    accel : QAccelerator, PipelinedAccelerator, TwoAgentAccelerator or QLearner
        The core it drives (built with ``trace=False``); only its signature and
        sizes are used here, the caller connects ``acc`` to it.
    clk_hz : int
        The clock frequency, reported by INFO.
    divisor : int
        The UART's clock cycles per bit, reported by INFO.
    timeout : int
        The frame time-out in clock cycles (:class:`~gateware.link.frames.FrameReceiver`;
        attribute ``timeout`` is the one it makes, which INFO reports).

    Members
    -------
    rx : ``In(stream.Signature(8))``, rx_error : ``In(1)``
        Bytes (and lost-character pulses) from :class:`gateware.link.uart.UARTRx`.
    tx : ``Out(stream.Signature(8))``
        Bytes to :class:`gateware.link.uart.UARTTx`.
    acc : ``In(accel.signature)``
        The accelerator's ports seen from the other side: on a board the link side of a
        :class:`gateware.link.crossing.LinkCrossing` (``wiring.connect(m, link.acc, crossing.host)``),
        whose snapshots its outputs are.
    configured : ``Out(1)``
        A CONFIG (LEARN_CONFIG) was accepted since reset.
    exchange : ``Out(1)``, waiting : ``In(1)``, cycles : ``In(32)``
        To :class:`gateware.link.crossing.LinkCrossing`, which ``acc`` connects to: the
        engine asks for a snapshot of the accelerator (``acc``'s outputs and ``cycles``)
        when a frame arrives and when it has carried a command out, and waits while
        ``waiting`` (each write word, ``start`` and snapshot is one exchange).

    Behaviour (docs/uart.md): a good frame is checked completely (length,
    state, every field) before anything is written; a frame with an error is
    answered by an ERROR reply and changes nothing. Records are sent only
    against credits (back-pressure): while the host has granted none, the
    accelerator's ``results.ready`` is 0 and it waits, losing nothing. A
    record is taken into the link's record register (spending a credit) when
    that is empty, and its frame is sent from there; replies go before records.

    Timing: a command of n payload bytes takes about 4 n + 20 cycles from its
    event to its reply being queued (two passes over the payload, 2 cycles a
    byte, and a registered stage for each verdict), plus the exchanges' waits
    (two, and one per word written); ``cycles`` of STATUS is the crossing's.
    """

    def __init__(self, accel, clk_hz, divisor, timeout, core_hz=None):
        if getattr(accel, "has_trace", False):
            raise ValueError("HostLink: build the accelerator with trace=False")
        self.accel = accel
        self.target = target_of(accel)
        self.receiver = FrameReceiver(int(timeout))
        self.clk_hz, self.divisor, self.timeout = int(clk_hz), int(divisor), self.receiver.timeout
        self.core_hz = self.clk_hz if core_hz is None else int(core_hz)
        self.info = info_payload(accel, clk_hz, divisor, self.timeout, self.core_hz)
        self.record_bytes = record_bytes(accel)
        super().__init__({
            "rx": In(stream.Signature(8)), "rx_error": In(1),
            "tx": Out(stream.Signature(8)),
            "acc": In(accel.signature),
            "configured": Out(1),
            "exchange": Out(1), "waiting": In(1), "cycles": In(32),
        })

    def elaborate(self, platform):
        m = Module()
        e = _Engine(self, m)
        e.frames()
        # the run state, and the way out of replies and records
        e.run_state()
        e.reply_registers()
        e.record_register()
        e.sender_arbiter()
        e.start_and_credits()
        # the executor: two passes over the payload (check, then commit)
        e.pass_registers()
        e.decoder()
        e.write_ports()
        e.read_ports()
        e.config_stage()
        e.verdict_registers()
        e.config_commit()
        with m.FSM():
            e.receive_states()
            e.decode_states()
            e.byte_states()
            e.verdict_states()
            e.carry_states()
            e.reply_states()
        return m


class _Engine(_EngineStates):
    """HostLink's logic as it is built into the module ``m``: one method a part, the nets as attributes.

    The parts are built in the order :meth:`HostLink.elaborate` calls them (a
    part uses the nets of those before it); the FSM's states are built inside
    its ``m.FSM()``.
    """

    def __init__(self, link, m):
        self.link, self.m = link, m
        self.acc, self.accel, self.tgt = link.acc, link.accel, link.target

    def frames(self):
        """The frame receiver and sender on the UART's streams; the event's ``cmd``, ``length``, the buffer's ``byte``."""
        m, link = self.m, self.link
        m.submodules.receiver = rcv = self.rcv = link.receiver
        m.submodules.sender = snd = self.snd = FrameSender()
        wiring.connect(m, wiring.flipped(link.rx), rcv.rx)
        m.d.comb += rcv.rx_error.eq(link.rx_error)
        wiring.connect(m, wiring.flipped(link.tx), snd.tx)

        self.ev = rcv.event
        self.cmd, self.length = self.ev.payload.cmd, self.ev.payload.length
        self.byte = rcv.buf.data

    def run_state(self):
        """The run configuration and ``configured``, the credits (granted, spent, left) and the record counter."""
        m, acc, tgt = self.m, self.acc, self.tgt
        cfg = self.cfg = {name: Signal.like(getattr(acc, name), name=f"cfg_{name}") for name, _ in tgt.fields}
        m.d.comb += [getattr(acc, name).eq(sig) for name, sig in cfg.items()]
        configured = self.configured = Signal()
        m.d.comb += self.link.configured.eq(configured)
        # credits left = granted - spent (mod 2**16; never over 65535): the commands change
        # granted, the records spent, so no register has two adders on its input
        granted = self.granted = Signal(16)
        spent = self.spent = Signal(16)
        credits = self.credits = Signal(16)   # credits left, a register a cycle behind (STATUS, the overflow check)
        m.d.sync += credits.eq(granted - spent)
        m.submodules.records = records_ctr = self.records_ctr = WideCounter(32)   # record frames sent since START
        self.records, self.cycles = records_ctr.value, self.link.cycles
        m.d.comb += records_ctr.restart.eq(acc.start)
        self.waiting = self.link.waiting

    def reply_registers(self):
        """The reply's type, length, payload shift register and pending flag; the STATUS and INFO bytes."""
        # A reply's payload is loaded whole into a shift register (INFO's bytes, a STATUS
        # snapshot, an error's two bytes) and goes out from its low byte, shifted on each
        # byte the sender takes: no multiplexer between a register and the UART.
        acc, tgt, info = self.acc, self.tgt, self.link.info
        self.reply_pending = Signal()
        self.reply_type = Signal(8)
        self.reply_len = Signal(8)
        reply_sh = self.reply_sh = Signal(8 * max(len(info), STATUS_BYTES, 2, *(word_bytes(b) for _, _, b in tgt.reads)))
        self.reply_val = Signal(len(reply_sh))   # the reply's bytes, chosen a cycle before they are queued
        saturated = acc.saturated if tgt.saturated else Const(0, 1)
        self.status = Cat(acc.busy, acc.done, acc.wr_ignored, self.configured, saturated, Const(0, 3),
                          self.credits, self.records, self.cycles)
        self.info_bits = int.from_bytes(info, "little")

    def record_register(self):
        """The record register: the accelerator's record taken into it against a credit (``results.ready``)."""
        # The record register: the accelerator's record is taken into it when it is empty and the
        # host has granted a credit (both registers, so results.ready is a register's AND); the
        # credit is spent then, and the register is emptied when the record's frame is sent.
        m, acc = self.m, self.acc
        rec = self.rec = Signal(8 * self.link.record_bytes)
        rec_full = self.rec_full = Signal()
        has_credit = Signal()      # granted != spent, a cycle late: safe, since a record taken fills rec
        record_taken = self.record_taken = Signal()
        ready = Signal()           # results.ready, one register: a cycle behind its terms, which is safe
        m.d.sync += ready.eq(~rec_full & has_credit & ~record_taken)   # (a record taken fills rec at once)
        m.d.comb += [acc.results.ready.eq(ready),
                     record_taken.eq(acc.results.valid & acc.results.ready)]
        m.d.sync += has_credit.eq(self.granted != self.spent)
        with m.If(record_taken):
            m.d.sync += [rec.eq(acc.results.payload.as_value()), rec_full.eq(1)]

    def sender_arbiter(self):
        """Who owns the frame sender, a reply (first) or a record, and the payload byte it is given."""
        m, snd = self.m, self.snd
        rec, rec_full, reply_sh, reply_pending = self.rec, self.rec_full, self.reply_sh, self.reply_pending
        # Who owns the sender, one-hot (no decoding on the shift registers' enables): a reply or a record.
        own_reply, own_rec = Signal(), Signal()
        with m.If(~own_reply & ~own_rec):
            with m.If(reply_pending):
                m.d.sync += own_reply.eq(1)
            with m.Elif(rec_full):
                m.d.sync += own_rec.eq(1)
        m.d.comb += snd.frame.valid.eq(own_reply | own_rec)
        with m.If(own_reply):
            m.d.comb += [snd.frame.payload.type.eq(self.reply_type), snd.frame.payload.length.eq(self.reply_len)]
        with m.Else():
            m.d.comb += [snd.frame.payload.type.eq(Reply.RECORD),
                         snd.frame.payload.length.eq(self.link.record_bytes)]
        record_sent = Signal()
        m.d.comb += record_sent.eq(own_rec & snd.frame.ready)
        with m.If(snd.frame.ready):
            m.d.sync += [own_reply.eq(0), own_rec.eq(0)]
            with m.If(own_reply):
                m.d.sync += reply_pending.eq(0)
        m.d.comb += self.records_ctr.inc.eq(record_sent)
        with m.If(record_sent):
            m.d.sync += rec_full.eq(0)

        # the payload byte for the sender: the low byte of the reply's or the record's register
        m.d.comb += snd.byte.eq(Mux(own_rec, rec[:8], reply_sh[:8]))
        with m.If(snd.advance & own_rec):
            m.d.sync += rec.eq(rec >> 8)
        with m.If(snd.advance & own_reply):
            m.d.sync += reply_sh.eq(reply_sh >> 8)

    def start_and_credits(self):
        """START's pulse, and the credits: set by START, added by CREDIT, one spent per record taken."""
        # START and CREDIT act through registers (start pulse, set, add) one cycle after the decision.
        m, granted, spent = self.m, self.granted, self.spent
        start = self.start = Signal()
        credit_set = self.credit_set = Signal()
        arg = self.arg = Signal(16)   # payload bytes 0 and 1, little-endian
        adding = self.adding = Signal()
        m.d.sync += [start.eq(0), credit_set.eq(0), adding.eq(0)]
        m.d.comb += self.acc.start.eq(start)
        with m.If(credit_set):
            m.d.sync += [granted.eq(arg), spent.eq(0)]
        with m.Else():
            with m.If(adding):
                m.d.sync += granted.eq(granted + arg)
            with m.If(self.record_taken):
                m.d.sync += spent.eq(spent + 1)

    def pass_registers(self):
        """A pass's registers: the payload pointer, the verdicts, the word being gathered and its address."""
        m, tgt = self.m, self.tgt
        self.running = Signal()   # busy, or a record still to send: a register, a cycle late
        m.d.sync += self.running.eq(self.acc.busy | self.start | self.rec_full)
        self.mm = self.accel.memmap
        self.ptr = Signal(8)
        self.left = Signal(8)     # payload bytes from ptr on
        self.commit = Signal()
        self.bad = Signal()       # a field out of range (VALUE)
        self.short = Signal()     # a write with a part of a word at its end (LENGTH)
        self.overflow = Signal()  # the credits granted would pass 65535 (VALUE)
        wb_max = max(word_bytes(bits) for _, _, bits in tgt.writes)
        self.word = Signal(8 * wb_max)
        self.sub = Signal(range(wb_max + 1))
        self.waddr = Signal(16)
        m.d.comb += [self.rcv.buf.addr.eq(self.ptr), self.rcv.buf.en.eq(1)]

    def any_of(self, commands):
        """1 if the decoded command is one of ``commands``."""
        return Cat(*(self.is_[c] for c in commands)).any()

    def decoder(self):
        """The command decoded into registers from the event, and the terms DECODE registers from them."""
        # The command decoded into registers, from the event (held until taken): valid from the
        # cycle after IDLE sees the event on.
        m, tgt, cmd, length = self.m, self.tgt, self.cmd, self.length
        is_ = self.is_ = {c: Signal(name=f"is_{c.name.lower()}") for c in Command}
        m.d.sync += [is_[c].eq(cmd == c) for c in Command]
        len_is = {n: Signal(name=f"len_is_{n}") for n in (0, 2, tgt.config_bytes)}
        len_ge2 = Signal()
        m.d.sync += [sig.eq(length == n) for n, sig in len_is.items()] + [len_ge2.eq(length >= 2)]
        self.known = Signal()     # these four registered in DECODE, from the decoded command
        self.ok_len = Signal()
        self.busy_now = Signal()
        self.unconfigured = Signal()

        self.known_c = self.any_of(tgt.commands)
        is_write = self.is_write = self.any_of(c for c, _, _ in tgt.writes)
        is_read = self.is_read = Signal()
        m.d.sync += is_read.eq(self.any_of(c for c, _, _ in tgt.reads) if tgt.reads else 0)
        is_config = self.is_config = is_[tgt.config]
        self.ok_len_c = Cat(
            (is_[Command.INFO] | is_[Command.STATUS]) & len_is[0],
            is_write & len_ge2,
            is_config & len_is[tgt.config_bytes],
            (is_[Command.START] | is_[Command.CREDIT] | is_read) & len_is[2],
        ).any()
        self.needs_idle = is_write | is_config | is_[Command.START] | is_read

    def write_ports(self):
        """The accelerator's write ports, driven from registers (the word's check and address a cycle earlier)."""
        m = self.m
        wr_regs = self.wr_regs = {}
        writing = self.writing = Signal()   # a write port's en is 1: its exchange is being asked
        for _, name, _ in self.tgt.writes:
            port = getattr(self.acc, name)
            r = {"addr": Signal.like(port.addr), "data": Signal.like(port.data), "en": Signal()}
            m.d.comb += [port.addr.eq(r["addr"]), port.data.eq(r["data"]), port.en.eq(r["en"])]
            m.d.sync += r["en"].eq(0)
            wr_regs[name] = r
        m.d.comb += writing.eq(Cat(*(r["en"] for r in wr_regs.values())).any())

    def read_ports(self):
        """The read ports (combinational, read while idle) at a READ's address; its word latched in ANSWER."""
        self.read_ok = Signal()   # the READ's address is inside the memory
        self.read_regs = []
        for _, name, bits in self.tgt.reads:
            port = getattr(self.acc, name)
            self.m.d.comb += [port.addr.eq(self.waddr), port.en.eq(1)]
            self.read_regs.append((port, {"as": Signal(name=f"as_{name}"), "data": Signal(bits, name=f"{name}_word")}))

    def config_stage(self):
        """CONFIG's staging register, its fields, and their checks (``cfg_wrong``, registered twice)."""
        # CONFIG: the payload is shifted into a staging register and checked there as a whole
        # at the end of the pass; the commit copies it into the run configuration.
        m, tgt, accel, cfg = self.m, self.tgt, self.accel, self.cfg
        stage = self.stage = Signal(8 * tgt.config_bytes)
        fields, offset = {}, 0
        for name, nbytes in tgt.fields:
            fields[name] = stage[8 * offset:8 * (offset + nbytes)]
            offset += nbytes
        self.fields = fields

        # Each check of the staged configuration in a register of its own, every cycle, and their
        # OR in the next (read in VERDICT, three cycles after the last byte is staged).
        wrong = [(v >> len(cfg[name])) != 0 for name, v in fields.items() if len(cfg[name]) < len(v)]
        wrong += [fields[name] == 0 for name in NONZERO]
        wrong += [fields["start_a"] >= accel.rows, fields["start_b"] >= accel.cols]
        checks = Signal(len(wrong))
        cfg_wrong = self.cfg_wrong = Signal()
        m.d.sync += [checks.eq(Cat(*wrong)), cfg_wrong.eq(checks.any())]

    def verdict_registers(self):
        """The verdict's code registers, one a stage (``code`` their OR), and the reply's ``kind``."""
        # Every verdict goes into a code register (0: OK) of its stage -- the receiver's event,
        # ``code_disp`` of DISPATCH, ``code_exec`` of DECIDE; at most one is not 0 -- and ``kind``;
        # ANSWER builds the reply from those registers alone.
        code_disp = self.code_disp = Signal(4)
        code_exec = self.code_exec = Signal(4)
        code = self.code = Signal(4)
        self.m.d.comb += code.eq(self.ev.payload.error | code_disp | code_exec)
        self.kind = Signal(_Reply)

    def config_commit(self):
        """A CONFIG's commit: the staged fields into the run configuration, in the cycle after DECIDE."""
        # Enabled by a register of its own (the configuration's many flip-flops see no decision logic).
        m = self.m
        set_config = self.set_config = Signal()
        m.d.sync += set_config.eq(0)
        with m.If(set_config):
            m.d.sync += self.configured.eq(1)
            m.d.sync += [sig.eq(self.fields[name]) for name, sig in self.cfg.items()]

    def begin_pass(self, second):
        """Start a pass over the payload: the check (``second`` False) or the commit."""
        self.m.d.sync += [self.ptr.eq(0), self.left.eq(self.length), self.commit.eq(second), self.bad.eq(0),
                          self.sub.eq(0)]

    def answer(self, c, k=None, reg=None):
        """Go to ANSWER with code ``c`` in ``reg`` (``code_disp`` if None) and, if given, kind ``k``."""
        m = self.m
        m.d.sync += (self.code_disp if reg is None else reg).eq(c)
        if k is not None:
            m.d.sync += self.kind.eq(k)
        m.next = "ANSWER"
