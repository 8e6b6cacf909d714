# amaranth: UnusedElaboratable=no
"""The UART against an independent model of the 8N1 line: the bits of each character, timed per cycle."""

import pytest
from amaranth.sim import Simulator

from gateware.link.frames import QuietTimer
from gateware.link.uart import UARTRx, UARTTx
from gateware.blocks.wide_counter import WideCounter


def line_bits(byte):
    """8N1: start 0, data bits least significant first, stop 1."""
    return [0, *((byte >> i) & 1 for i in range(8)), 1]


@pytest.mark.parametrize("divisor", [4, 7, 16])
def test_tx_waveform_cycle_by_cycle(divisor):
    """Characters offered back to back: each bit exactly ``divisor`` cycles, no gap between them."""
    data = [0x00, 0xFF, 0xA5, 0x3C]
    dut = UARTTx(divisor)
    samples = []

    async def sampler(ctx):
        async for _, _, tx in ctx.tick().sample(dut.tx):
            samples.append(tx)

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(_feeder(dut, data))
    sim.add_testbench(sampler, background=True)
    sim.run_until(1e-6 * (10 * divisor * len(data) + 20))
    first = samples.index(0)
    want = [bit for b in data for bit in line_bits(b) for _ in range(divisor)]
    assert first <= 2
    assert samples[first:first + len(want)] == want
    assert all(s == 1 for s in samples[:first] + samples[first + len(want):])


def _feeder(dut, data):
    async def feed(ctx):
        for b in data:
            ctx.set(dut.data.payload, b)
            ctx.set(dut.data.valid, 1)
            await ctx.tick().until(dut.data.valid & dut.data.ready)
        ctx.set(dut.data.valid, 0)
    return feed


def run_rx(divisor, chars, host_divisor=None, stop_bits=None, ready=True):
    """Drive ``chars`` on rx with ``host_divisor`` cycles a bit; return (bytes received, error pulses)."""
    host_divisor = host_divisor or divisor
    dut = UARTRx(divisor)
    got, errors = [], []

    async def drive(ctx):
        ctx.set(dut.data.ready, int(ready))
        await ctx.tick().repeat(3)
        t = 0.0
        for i, c in enumerate(chars):
            bits = line_bits(c)
            if stop_bits is not None:
                bits[-1] = stop_bits[i]
            for bit in bits:
                ctx.set(dut.rx, bit)
                t += host_divisor
                await ctx.tick().repeat(int(round(t)) - int(round(t - host_divisor)))
        ctx.set(dut.rx, 1)
        await ctx.tick().repeat(4 * divisor)

    async def watch(ctx):
        async for _, _, valid, ready, payload, err in ctx.tick().sample(
                dut.data.valid, dut.data.ready, dut.data.payload, dut.error):
            if valid and ready:
                got.append(payload)
            if err:
                errors.append(1)

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(drive)
    sim.add_testbench(watch, background=True)
    sim.run()
    return got, len(errors)


@pytest.mark.parametrize("divisor", [4, 8, 16])
def test_rx_back_to_back(divisor):
    chars = [0x55, 0x00, 0xFF, 0xA5, 0x81, 0x7E]
    assert run_rx(divisor, chars) == (chars, 0)


@pytest.mark.parametrize("skew", [0.97, 1.03])
def test_rx_tolerates_a_few_percent(skew):
    chars = [0x13, 0xEC, 0xA5, 0x5A]
    assert run_rx(16, chars, host_divisor=16 * skew) == (chars, 0)


def test_rx_framing_error_drops_the_character():
    got, errors = run_rx(8, [0x11, 0x22, 0x33], stop_bits=[1, 0, 1])
    assert got == [0x11, 0x33] and errors == 1


def test_rx_overrun_keeps_the_first_and_flags_the_rest():
    got, errors = run_rx(8, [0x11, 0x22, 0x33], ready=False)
    assert got == [] and errors == 2


@pytest.mark.parametrize("timeout", [1, 7, 256, 257, 1000, 1_250_000])
def test_quiet_timer_plan(timeout):
    """The prescaled time-out is the asked one, or at most 1/256 (and a cycle) longer, in at most
    256 ticks of a power of two of cycles."""
    k, n, cycles = QuietTimer.plan(timeout)
    assert n <= QuietTimer.MAX_TICKS and timeout <= cycles <= timeout * (1 + 1 / 256) + 1
    assert cycles == (timeout if timeout <= 256 else n * 2 ** k + 1)


@pytest.mark.parametrize("timeout", [5, 300, 1000])
def test_quiet_timer_rises_timeout_cycles_after_the_restart(timeout):
    """Cycle by cycle: a restart in cycle 0 makes quiet 0 in cycles 1 .. T and 1 from T + 1 (T the
    timer's ``timeout``), and a restart in the middle starts the count again."""
    dut = QuietTimer(timeout)
    t = dut.timeout
    seen = []

    async def bench(ctx):
        assert ctx.get(dut.quiet) == 1                       # quiet from reset
        for gap in (t + 5, t // 2, t + 3):
            ctx.set(dut.restart, 1)
            await ctx.tick()
            ctx.set(dut.restart, 0)
            for _ in range(gap):
                seen.append(ctx.get(dut.quiet))
                await ctx.tick()

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
    g1, g2 = t + 5, t // 2
    first, second, third = seen[:g1], seen[g1:g1 + g2], seen[g1 + g2:]
    assert first == [0] * t + [1] * 5            # cycles 1..T quiet 0, then 1
    assert second == [0] * g2                    # restarted before the time-out: never quiet
    assert third == [0] * t + [1] * 3


def test_wide_counter_counts_exactly_across_the_halves():
    """A 12-bit counter in halves of 4: every cycle's value equals a plain count of the pulses
    (a restart to 1 included), across many carries from the low half."""
    dut = WideCounter(12, restart_value=1, low_bits=4)
    pattern = [1, 1, 0, 1, 1, 1, 0, 0, 1]

    async def bench(ctx):
        want = 0
        for cycle in range(700):
            restart = cycle == 300
            inc = pattern[cycle % len(pattern)]
            ctx.set(dut.restart, restart)
            ctx.set(dut.inc, inc)
            assert ctx.get(dut.value) == want, cycle
            await ctx.tick()
            want = 1 if restart else (want + inc) % 4096

    sim = Simulator(dut)
    sim.add_clock(1e-6)
    sim.add_testbench(bench)
    sim.run()
