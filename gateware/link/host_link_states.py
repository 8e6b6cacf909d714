"""The host link's protocol engine, its state machine's states (docs/uart.md): receiving a frame, decoding and checking the command, reading its payload byte by byte, the verdict, carrying the command out, and the reply."""

from amaranth.hdl import Cat, Const, Signal, Value
from gateware.link.frames import Error
from gateware.link.replies import STATUS_BYTES, Reply, _Reply
from gateware.link.target import Command, word_bytes


class _EngineStates:
    """The methods of :class:`_Engine` moved here (a mixin: it builds into the same module)."""

    def receive_states(self):
        """IDLE and SNAP: a frame's event taken, and a snapshot of the accelerator (an exchange) as it arrives."""
        m, ev, waiting = self.m, self.ev, self.waiting
        with m.State("IDLE"):
            self.begin_pass(False)
            m.d.sync += [self.code_disp.eq(0), self.code_exec.eq(0), self.kind.eq(_Reply.EMPTY)]
            with m.If(ev.valid & ~self.reply_pending & ~waiting):
                m.d.comb += self.link.exchange.eq(1)          # the accelerator's state, fresh
                m.next = "SNAP"
        with m.State("SNAP"):
            with m.If(~waiting):
                with m.If(ev.payload.error != 0):
                    m.next = "ANSWER"
                with m.Else():
                    m.next = "DECODE"

    def decode_states(self):
        """DECODE and DISPATCH: the verdicts on the command itself (UNKNOWN, LENGTH, BUSY, STATE), INFO, STATUS."""
        m, is_, answer = self.m, self.is_, self.answer
        with m.State("DECODE"):
            m.d.sync += [self.known.eq(self.known_c), self.ok_len.eq(self.ok_len_c),
                         self.busy_now.eq(self.needs_idle & self.running),
                         self.unconfigured.eq(is_[Command.START] & ~self.configured)]
            m.next = "DISPATCH"
        with m.State("DISPATCH"):
            with m.If(~self.known):
                answer(Error.UNKNOWN)
            with m.Elif(~self.ok_len):
                answer(Error.LENGTH)
            with m.Elif(self.busy_now):
                answer(Error.BUSY)
            with m.Elif(self.unconfigured):
                answer(Error.STATE)
            with m.Elif(is_[Command.INFO]):
                answer(0, _Reply.INFO)
            with m.Elif(is_[Command.STATUS]):
                answer(0, _Reply.STATUS)
            with m.Else():
                m.next = "READ"

    def word_step(self, wbytes, bits, port, last):
        """USE of a write's word byte: shifted into ``word``; at the word's ``last`` byte, checked and written."""
        m, word, sub, waddr = self.m, self.word, self.sub, self.waddr
        shifted = Cat(word[8:8 * wbytes], self.byte)     # the word with this byte shifted in
        with m.If(last):                                 # sub == wbytes - 1, registered in READ
            m.d.sync += [sub.eq(0), waddr.eq(self.waddr_inc)]
            ok = self.addr_ok & ((shifted >> bits) == 0 if bits < 8 * wbytes else 1)
            with m.If(~ok):
                m.d.sync += self.bad.eq(1)
            r = self.wr_regs[port]
            m.d.sync += [r["addr"].eq(waddr), r["data"].eq(shifted[:bits]), r["en"].eq(self.commit & ok)]
        with m.Else():
            m.d.sync += [sub.eq(sub + 1), word[:8 * wbytes].eq(shifted)]

    def byte_states(self):
        """READ and USE, a payload byte each time round: READ registers what USE needs about byte ``ptr``."""
        m, tgt, byte, is_ = self.m, self.tgt, self.byte, self.is_
        ptr, left, waddr, arg = self.ptr, self.left, self.waddr, self.arg
        at_last = Signal()         # ptr is the payload's last byte
        in_words = Signal()        # ptr is past a write's address
        at_0, at_1 = Signal(), Signal()   # ptr is 0, 1
        waddr_inc = self.waddr_inc = Signal.like(waddr)   # waddr + 1
        word_end = {c: Signal(name=f"word_end_{c.name.lower()}") for c, _, _ in tgt.writes}   # sub at the last byte
        addr_ok = self.addr_ok = Signal()   # waddr is inside the memory
        with m.State("READ"):          # the buffer's read port shows byte ptr in the next cycle
            m.d.sync += [at_last.eq(left == 1), in_words.eq(ptr >= 2), addr_ok.eq(waddr < self.mm.depth),
                         at_0.eq(ptr == 0), at_1.eq(ptr == 1), waddr_inc.eq(waddr + 1)]
            m.d.sync += [word_end[c].eq(self.sub == word_bytes(bits) - 1) for c, _, bits in tgt.writes]
            with m.If(~self.waiting & ~self.writing):      # the word written last has crossed
                m.next = "USE"
        with m.State("USE"):
            with m.If(at_0):
                m.d.sync += arg[:8].eq(byte)
            with m.If(at_1):
                m.d.sync += [arg[8:].eq(byte), waddr.eq(Cat(arg[:8], byte))]
            with m.If(self.is_config):
                m.d.sync += self.stage.eq(Cat(self.stage[8:], byte))
            for c, name, bits in tgt.writes:
                with m.If(is_[c] & in_words):
                    self.word_step(word_bytes(bits), bits, name, word_end[c])
            m.d.sync += [ptr.eq(ptr + 1), left.eq(left - 1)]
            with m.If(at_last):
                m.next = "END"
            with m.Else():
                m.next = "READ"

    def verdict_states(self):
        """END, SETTLE, VERDICT and DECIDE: a pass's verdicts registered, then LENGTH, VALUE or on."""
        m, bad = self.m, self.bad
        with m.State("END"):           # the pass's verdicts, registered
            m.d.sync += [
                self.short.eq(self.is_write & (self.sub != 0)),
                self.overflow.eq((self.credits + self.arg)[16]),
            ]
            m.next = "SETTLE"
        with m.State("SETTLE"):        # cfg_wrong follows the staged bytes
            m.d.sync += self.read_ok.eq(self.waddr < self.mm.depth)
            m.next = "VERDICT"
        with m.State("VERDICT"):
            m.d.sync += bad.eq(bad | (self.is_config & self.cfg_wrong) | (self.is_[Command.CREDIT] & self.overflow)
                               | (self.is_read & ~self.read_ok))
            m.next = "DECIDE"
        with m.State("DECIDE"):
            with m.If(self.short):
                self.answer(Error.LENGTH, reg=self.code_exec)
            with m.Elif(bad):
                self.answer(Error.VALUE, reg=self.code_exec)
            with m.Elif(~self.commit):
                m.next = "PASS2"
            with m.Else():
                m.next = "CARRY"

    def carry_states(self):
        """After a good pass: CARRY, EXCHANGE and AWAIT carry the command out; PASS2 starts the commit pass."""
        m, is_ = self.m, self.is_
        with m.State("CARRY"):         # the last word written has crossed: act
            with m.If(~self.waiting & ~self.writing):
                m.d.sync += self.set_config.eq(self.is_config)     # copied in the next cycle (EXCHANGE)
                with m.If(is_[Command.START]):
                    m.d.sync += [self.start.eq(1), self.credit_set.eq(1)]
                with m.If(is_[Command.CREDIT]):
                    m.d.sync += self.adding.eq(1)
                m.next = "EXCHANGE"
        with m.State("EXCHANGE"):      # start (if any) and a snapshot after it, the READ's word
            m.d.comb += self.link.exchange.eq(1)
            m.next = "AWAIT"
        with m.State("AWAIT"):
            with m.If(~self.waiting):
                m.next = "ANSWER"
        with m.State("PASS2"):
            self.begin_pass(True)
            m.next = "READ"

    def reply_states(self):
        """ANSWER, REPLY, QUEUE and RELEASE: the reply built from the verdict's registers, queued, the event taken."""
        m, cmd, tgt, read_regs = self.m, self.cmd, self.tgt, self.read_regs
        reply_type, reply_len, reply_val = self.reply_type, self.reply_len, self.reply_val
        failed, as_info, as_status = Signal(), Signal(), Signal()
        code_r = Signal(4)
        status_r = Signal(8 * STATUS_BYTES)
        with m.State("ANSWER"):        # the verdict and the STATUS snapshot, registered
            m.d.sync += [failed.eq(self.code != 0), code_r.eq(self.code), status_r.eq(self.status),
                         as_info.eq(self.kind == _Reply.INFO), as_status.eq(self.kind == _Reply.STATUS)]
            for (c, _, _), (port, r) in zip(tgt.reads, read_regs):   # the word read, and which
                m.d.sync += [r["as"].eq(self.is_[c]), r["data"].eq(Value.cast(port.data))]
            m.next = "REPLY"
        with m.State("REPLY"):         # the reply, from those registers (its bytes into reply_val)
            with m.If(failed):
                m.d.sync += [reply_type.eq(Reply.ERROR), reply_len.eq(2), reply_val.eq(Cat(code_r, Const(0, 4), cmd))]
            with m.Else():
                m.d.sync += reply_type.eq(Reply.OK | cmd)
                with m.If(as_info):
                    m.d.sync += [reply_len.eq(len(self.link.info)), reply_val.eq(self.info_bits)]
                with m.Elif(as_status):
                    m.d.sync += [reply_len.eq(STATUS_BYTES), reply_val.eq(status_r)]
                for (_, _, bits), (_, r) in zip(tgt.reads, read_regs):
                    with m.Elif(r["as"]):
                        m.d.sync += [reply_len.eq(word_bytes(bits)), reply_val.eq(r["data"])]
                with m.Else():
                    m.d.sync += reply_len.eq(0)
            m.next = "QUEUE"
        with m.State("QUEUE"):         # the bytes into the sender's shift register: a cycle of its own,
            m.d.sync += [self.reply_sh.eq(reply_val), self.reply_pending.eq(1)]   # so that its load is one mux
            m.next = "RELEASE"
        with m.State("RELEASE"):       # the reply is queued: free the receiver for the next frame
            m.d.comb += self.ev.ready.eq(1)
            m.next = "IDLE"
