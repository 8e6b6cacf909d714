"""A pyserial-like port whose other end is the board design in ``amaranth.sim``, bit by bit.

:class:`SimSerial` drives the design's UART ``rx`` pin with 8N1 characters of
exactly ``divisor`` clock cycles a bit (start bit 0, data bits least significant
first, stop bit 1) and decodes what the design puts on its ``tx`` pin the same
way, sampling each bit in its middle. It knows nothing of the gateware's UART:
it is an independent model of the line.

Time is simulated: ``timeout`` (as pyserial's, in seconds) counts simulated
seconds at the design's ``clk_hz`` (its ``link`` clock; the accelerator's ``sync``
clock runs at its ``core_hz``, with no phase relation), and the simulation
advances only while :meth:`SimSerial.read` waits for bytes.
"""

from collections import deque

from amaranth.sim import Simulator

#: Simulated time the port advances in one step while waiting for bytes, in bit times.
_STEP_BITS = 10


async def _ticks(ctx, n):
    """``n`` clock edges (a plain loop: ``tick().repeat`` leaves an async generator behind when the
    simulation is dropped mid-wait)."""
    for _ in range(n):
        await ctx.tick("link")


class SimSerial:
    """A serial port (``write``, ``read``, ``in_waiting``, ``timeout``, ``reset_input_buffer``,
    ``close``) connected to the ``rx``/``tx`` pins of a :class:`gateware.link.board.BoardDesign`.

    Parameters
    ----------
    design : BoardDesign
        The complete board design; its ``clk_hz`` and ``core_hz`` are the simulated clocks of
        its ``link`` and ``sync`` domains.
    timeout : float, optional
        Read time-out in simulated seconds (None: wait for ever, as pyserial).
    divisor : int, optional
        The host's bit time in clock cycles (default the design's): a test can
        make it differ to check the UART's tolerance.
    fault : callable, optional
        Applied to the bytes of every ``write`` before they reach the line.
    vcd : str, optional
        Write a waveform of the whole session to this file (closed by :meth:`close`).

    Attributes
    ----------
    cycle : int
        ``link`` clock cycles simulated so far.
    written, received : int
        Bytes put on the ``rx`` line, bytes decoded from ``tx``.
    framing_errors : int
        Characters from the design whose stop bit was 0 (a UART bug; the
        tests require 0).
    """

    def __init__(self, design, timeout=None, divisor=None, fault=None, vcd=None):
        self.design = design
        self.clk_hz = design.clk_hz
        self.divisor = divisor or design.divisor
        self.design_divisor = design.divisor
        self.timeout = timeout
        self.fault = fault
        self._out = deque()
        self._in = bytearray()
        self.cycle = 0
        self.written = 0
        self.received = 0
        self.framing_errors = 0
        self.is_open = True
        self._sim = Simulator(design)
        self._sim.add_clock(1 / self.clk_hz, domain="link")
        # the accelerator's clock starts a third of a period late: the domains have no phase relation
        self._sim.add_clock(1 / design.core_hz, phase=1 / (3 * design.core_hz), domain="sync")
        self._sim.add_testbench(self._drive_rx, background=True)
        self._sim.add_testbench(self._sample_tx, background=True)
        self._vcd = None
        if vcd:
            self._vcd = self._sim.write_vcd(str(vcd))
            self._vcd.__enter__()

    # --- the line ------------------------------------------------------------------------
    async def _drive_rx(self, ctx):
        rx = self.design.rx
        ctx.set(rx, 1)
        while True:
            if not self._out:
                await ctx.tick("link")
                continue
            byte = self._out.popleft()
            for bit in [0, *((byte >> i) & 1 for i in range(8)), 1]:
                ctx.set(rx, bit)
                await _ticks(ctx, self.divisor)
            self.written += 1

    async def _sample_tx(self, ctx):
        tx = self.design.tx
        d = self.design_divisor
        while True:
            await ctx.negedge(tx)                     # the start bit begins
            await _ticks(ctx, d // 2)           # its middle
            if ctx.get(tx):
                continue                              # a glitch, not a start bit
            value = 0
            for i in range(8):
                await _ticks(ctx, d)
                value |= ctx.get(tx) << i
            await _ticks(ctx, d)
            if not ctx.get(tx):
                self.framing_errors += 1
                continue
            self._in.append(value)
            self.received += 1

    def _advance(self, cycles):
        self._sim.run_until((self.cycle + cycles) / self.clk_hz)
        self.cycle += cycles

    # --- pyserial's interface -------------------------------------------------------------
    def write(self, data):
        data = bytes(data)
        self._out.extend(self.fault(data) if self.fault else data)
        return len(data)

    def flush(self):
        """Advance until every written byte is on the line."""
        while self._out:
            self._advance(_STEP_BITS * self.divisor)

    def read(self, size=1):
        """Up to ``size`` bytes; fewer if ``timeout`` simulated seconds pass first."""
        limit = None if self.timeout is None else self.cycle + round(self.timeout * self.clk_hz)
        step = _STEP_BITS * self.divisor
        while len(self._in) < size:
            if limit is not None and self.cycle >= limit:
                break
            self._advance(step if limit is None else max(1, min(step, limit - self.cycle)))
        out = bytes(self._in[:size])
        del self._in[:size]
        return out

    @property
    def in_waiting(self):
        return len(self._in)

    def reset_input_buffer(self):
        self._in.clear()

    def run_for(self, seconds):
        """Let ``seconds`` of simulated time pass (the host sleeping)."""
        self._advance(round(seconds * self.clk_hz))

    def close(self):
        if self._vcd is not None:
            self._vcd.__exit__(None, None, None)
            self._vcd = None
        self.is_open = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
