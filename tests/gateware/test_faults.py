# amaranth: UnusedElaboratable=no
"""The accelerator top under faults and edge cases of its busy policy, in amaranth.sim,
against the reference model (sw.model.run).

* a synchronous reset (the ``rst`` of the sync domain) in the middle of a run,
  then a new start: correct and complete results for the new run;
* SRAM writes while busy, including the phase where only the last record is
  still waiting for the consumer: dropped, ``wr_ignored`` sticky until the
  next accepted start;
* ``start`` while busy, held high, or in the cycle the last record is taken:
  ignored, the run yields exactly its records;
* runs of the largest episode count the counters hold (2**episode_bits - 1).

tests/gateware/test_top.py covers the plain cases (writes and start pulses
while running, 255 x 1-step episodes with an always-ready consumer); these
tests do not repeat them.
"""

from dataclasses import astuple

import numpy as np
import pytest
from amaranth.hdl import ClockDomain, Module
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.record import Record
from qaccel.maps import parse_map, random_map
from qaccel.pack import pack
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import build, load_image, run_job, simulate_amaranth
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q




def model(grid, q, run, start=None, trace=None):
    g = grid if start is None else grid.with_start(start)
    return model_run(g, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery,
                     trace=trace)


def simulate(dut, bench):
    """Run ``bench(ctx, rst)`` on ``dut`` inside a module that owns the sync domain,
    so that the testbench can drive the domain's reset ``rst``."""
    m = Module()
    m.domains.sync = cd = ClockDomain("sync")
    m.submodules.dut = dut
    sim = Simulator(m)
    sim.add_clock(1e-8)

    async def testbench(ctx):
        await bench(ctx, cd.rst)
    sim.add_testbench(testbench)
    sim.run()


async def configure_and_start(ctx, dut, run, start, ready=1):
    """Set the configuration inputs and pulse ``start`` (edge 0 samples it)."""
    for sig, val in ((dut.episodes, run.episodes), (dut.max_steps, run.max_steps),
                     (dut.start_a, start[0]), (dut.start_b, start[1]), (dut.epsilon, run.epsilon),
                     (dut.seed, run.seed), (dut.slippery, int(run.slippery))):
        ctx.set(sig, val)
    ctx.set(dut.results.ready, ready)
    ctx.set(dut.start, 1)
    await ctx.tick()
    ctx.set(dut.start, 0)


def take(ctx, dut):
    """The record transferred in the current cycle, or None."""
    if ctx.get(dut.results.valid) and ctx.get(dut.results.ready):
        p = ctx.get(dut.results.payload)
        return Record(p.episode, Tile(p.last_tile), p.steps, p.reward)
    return None


def assert_idle_after_reset(ctx, dut):
    assert ctx.get(dut.busy) == 0
    assert ctx.get(dut.done) == 0
    assert ctx.get(dut.wr_ignored) == 0
    assert ctx.get(dut.results.valid) == 0
    assert ctx.get(dut.trace.valid) == 0


def free_cells(grid):
    return [(a, b) for a in range(grid.rows) for b in range(grid.cols)
            if grid.tiles[a, b] in (Tile.S, Tile.T)]


# --- reset in the middle of a run -----------------------------------------------------------------

GRID_A = random_map(5, 7, np.random.default_rng(34))
Q_A = random_q(GRID_A, 8, 34)       # RUN_A: episodes of 25, 6, 23, 25, 14, 7 steps
RUN_A = RunConfig.make(6, 25, epsilon=20000, seed=7, slippery=True)
RUN_B = RunConfig.make(4, 30, epsilon=5000, seed=1234, slippery=False)


def reset_then_new_run(reset_after, ready_fn, reset_cycles=1, rst_with_start=False):
    """Start RUN_A, assert ``rst`` in cycle ``reset_after`` >= 2 (cycle 0 is the one in which
    ``start`` is 1; consumer ready per ``ready_fn``), then run RUN_B from another start. Returns (busy at the reset, records, cycles, trace)."""
    image = pack(GRID_A, Q_A)
    dut = build(image)
    start_b = free_cells(GRID_A)[-1]
    out = {}

    async def bench(ctx, rst):
        await configure_and_start(ctx, dut, RUN_A, GRID_A.start, ready=int(ready_fn(0)))
        # A write attempt while busy sets wr_ignored; the reset must clear it.
        ctx.set(dut.env_wr.en, 1)
        await ctx.tick()
        ctx.set(dut.env_wr.en, 0)
        assert ctx.get(dut.wr_ignored) == 1
        for cycle in range(2, reset_after + 1):
            ctx.set(dut.results.ready, int(ready_fn(cycle)))
            if cycle < reset_after:
                await ctx.tick()
        out["busy"] = ctx.get(dut.busy)
        ctx.set(rst, 1)
        ctx.set(dut.start, int(rst_with_start))   # a start during reset is lost, not latched
        for _ in range(reset_cycles):
            await ctx.tick()
        ctx.set(rst, 0)
        ctx.set(dut.start, 0)
        assert_idle_after_reset(ctx, dut)
        for _ in range(3):                        # and it stays idle
            await ctx.tick()
            assert_idle_after_reset(ctx, dut)
        trace = []
        out["records"], out["cycles"] = await run_job(ctx, dut, start_b, RUN_B, trace=trace)
        out["trace"] = trace
        assert ctx.get(dut.done) == 1 and ctx.get(dut.wr_ignored) == 0
    simulate(dut, bench)
    return out, start_b


def check_run_b(out, start_b):
    want_trace = []
    want = model(GRID_A, Q_A, RUN_B, start_b, trace=want_trace)
    assert out["records"] == want
    assert [tuple(t) for t in out["trace"]] == [astuple(s) for s in want_trace]
    assert out["cycles"] == sum(r.steps for r in want) + 2


@pytest.mark.parametrize("reset_after,ready", [
    (2, "always"),      # at the second step of the first episode
    (25, "always"),     # in the cycle of the step that ends the first episode (reset wins)
    (26, "always"),     # in the cycle its record is transferred
    (40, "never"),      # while a record waits for a consumer that is not ready
    (70, "half"),       # several episodes in, with a stalling consumer
])
def test_reset_mid_run_then_new_run(reset_after, ready):
    ready_fn = {"always": lambda c: True, "never": lambda c: False, "half": lambda c: c % 2 == 0}[ready]
    out, start_b = reset_then_new_run(reset_after, ready_fn)
    assert out["busy"] == 1
    check_run_b(out, start_b)


def test_long_reset_with_start_held_is_ignored():
    out, start_b = reset_then_new_run(12, lambda c: c % 3 != 0, reset_cycles=4, rst_with_start=True)
    assert out["busy"] == 1
    check_run_b(out, start_b)


@settings(max_examples=12, deadline=None)
@given(st.integers(2, 130), st.floats(0.1, 1.0), st.integers(0, 2 ** 32 - 1))
def test_reset_at_any_cycle(reset_after, p, seed):
    rng = np.random.default_rng(seed)
    ready = rng.random(4096) < p
    out, start_b = reset_then_new_run(reset_after, lambda c: bool(ready[c]))
    check_run_b(out, start_b)


def test_reset_keeps_the_sram_contents():
    """SRAM words are not registers: a reset leaves what the write ports stored (here another
    map and policy than the init contents), and the next run uses it."""
    grid_b = random_map(5, 7, np.random.default_rng(32))
    q_b = random_q(grid_b, 8, 32)
    image_a, image_b = pack(GRID_A, Q_A), pack(grid_b, q_b)
    dut = build(image_a)
    out = {}

    async def bench(ctx, rst):
        await load_image(ctx, dut, image_b)
        await configure_and_start(ctx, dut, RUN_A, grid_b.start, ready=0)   # stays busy
        for _ in range(15):
            await ctx.tick()
        assert ctx.get(dut.busy)
        ctx.set(rst, 1)
        await ctx.tick()
        ctx.set(rst, 0)
        assert_idle_after_reset(ctx, dut)
        out["b"] = await run_job(ctx, dut, grid_b.start, RUN_A)
    simulate(dut, bench)
    assert out["b"][0] == model(grid_b, q_b, RUN_A)


# --- writes while busy -------------------------------------------------------------------------------

def test_writes_while_last_record_waits_are_dropped():
    """busy lasts until the last record is taken: writes in the cycles after the last step,
    while the record waits for the consumer, are dropped too; wr_ignored is set from the cycle
    after the attempt, survives done and an ignored start, and is cleared by an accepted start.
    A write in the first idle cycle is stored."""
    grid = parse_map("STTE\nTTTT")
    right = 1
    q = q_for_actions(grid, 4, right)
    image = pack(grid, q)
    mm = image.memmap
    dut = build(image)
    run = RunConfig.make(1, 10)
    want = model(grid, q, run)
    assert want == [Record(0, Tile.E, 3, 1)]
    out = {}

    async def bench(ctx, rst):
        await configure_and_start(ctx, dut, run, grid.start, ready=0)
        for _ in range(3):                         # the three steps
            assert ctx.get(dut.trace.valid) == 1
            await ctx.tick()
        # Running has finished; the record waits. busy is still 1.
        for _ in range(5):
            assert ctx.get(dut.trace.valid) == 0
            assert ctx.get(dut.results.valid) == 1 and ctx.get(dut.busy) == 1
            await ctx.tick()
        assert ctx.get(dut.wr_ignored) == 0
        # Try to turn the goal into an obstacle (environment port only).
        ctx.set(dut.env_wr.addr, mm.address(0, 3))
        ctx.set(dut.env_wr.data, int(Tile.O))
        ctx.set(dut.env_wr.en, 1)
        assert ctx.get(dut.wr_ignored) == 0        # a register: not yet
        await ctx.tick()
        ctx.set(dut.env_wr.en, 0)
        assert ctx.get(dut.wr_ignored) == 1
        # A policy write alone sets it too (already set; it stays set), and a start is ignored.
        ctx.set(dut.policy_wr.addr, mm.address(0, 0))
        ctx.set(dut.policy_wr.data, 0)             # "left"
        ctx.set(dut.policy_wr.en, 1)
        ctx.set(dut.start, 1)
        await ctx.tick()
        ctx.set(dut.policy_wr.en, 0)
        ctx.set(dut.start, 0)
        assert ctx.get(dut.wr_ignored) == 1 and ctx.get(dut.busy) == 1
        # The consumer takes the record: done, the flag stays.
        ctx.set(dut.results.ready, 1)
        records = [take(ctx, dut)]
        await ctx.tick()
        assert ctx.get(dut.done) == 1 and ctx.get(dut.busy) == 0 and ctx.get(dut.wr_ignored) == 1
        out["first"] = records
        # Nothing was written: the same run gives the same record; the accepted start clears the flag.
        out["again"], _ = await run_job(ctx, dut, grid.start, run)
        assert ctx.get(dut.wr_ignored) == 0
        # A write in the first idle cycle (done = 1) is stored and seen by the next run.
        assert ctx.get(dut.done) == 1
        ctx.set(dut.env_wr.addr, mm.address(0, 2))
        ctx.set(dut.env_wr.data, int(Tile.O))
        ctx.set(dut.env_wr.en, 1)
        await ctx.tick()
        ctx.set(dut.env_wr.en, 0)
        assert ctx.get(dut.wr_ignored) == 0
        out["written"], _ = await run_job(ctx, dut, grid.start, run)
    simulate(dut, bench)
    assert out["first"] == want and out["again"] == want
    assert out["written"] == [Record(0, Tile.O, 2, 0)]


@pytest.mark.parametrize("port", ["env", "policy"])
def test_single_port_write_while_running_sets_wr_ignored(port):
    grid = random_map(4, 4, np.random.default_rng(41))
    q = random_q(grid, 4, 41)
    image = pack(grid, q)
    dut = build(image)
    run = RunConfig.make(5, 20, epsilon=30000, seed=41, slippery=True)
    out = {}

    async def bench(ctx, rst):
        await configure_and_start(ctx, dut, run, grid.start)
        wr = dut.env_wr if port == "env" else dut.policy_wr
        records = []
        cycle = 1
        while not ctx.get(dut.done):
            ctx.set(wr.en, cycle % 4 == 1)
            ctx.set(wr.addr, cycle % 16)
            ctx.set(wr.data, cycle % 4 if port == "env" else cycle % (1 << image.word_bits))
            rec = take(ctx, dut)
            if rec:
                records.append(rec)
            await ctx.tick()
            assert ctx.get(dut.wr_ignored) == 1     # set at the first edge (cycle 1 writes)
            cycle += 1
            assert cycle < 500
        ctx.set(wr.en, 0)
        out["busy_run"] = records
        out["again"], _ = await run_job(ctx, dut, grid.start, run)
    simulate(dut, bench)
    want = model(grid, q, run)
    assert out["busy_run"] == want and out["again"] == want


# --- start while busy ---------------------------------------------------------------------------------

def test_start_held_high_runs_back_to_back():
    """start held at 1 throughout: ignored while busy, so the run yields exactly its records;
    it is accepted in the first idle cycle (done is 1 for that one cycle) and latches the
    configuration present then, not the one of the first run."""
    grid = random_map(4, 5, np.random.default_rng(51))
    q = random_q(grid, 8, 51)
    dut = build(pack(grid, q))
    run1 = RunConfig.make(3, 15, epsilon=25000, seed=9, slippery=True)
    run2 = RunConfig.make(2, 6, epsilon=65535, seed=10, slippery=False)
    start2 = free_cells(grid)[0]
    out = {"runs": [[], []], "done_cycles": 0}

    async def bench(ctx, rst):
        await configure_and_start(ctx, dut, run1, grid.start, ready=1)
        ctx.set(dut.start, 1)                     # and keep it high
        # From the second cycle on, present run2's configuration (run1 is latched).
        for sig, val in ((dut.episodes, run2.episodes), (dut.max_steps, run2.max_steps),
                         (dut.start_a, start2[0]), (dut.start_b, start2[1]),
                         (dut.epsilon, run2.epsilon), (dut.seed, run2.seed),
                         (dut.slippery, int(run2.slippery))):
            ctx.set(sig, val)
        which = 0
        for cycle in range(1, 400):
            ctx.set(dut.results.ready, int(cycle % 5 != 0))
            if ctx.get(dut.done):
                out["done_cycles"] += 1
                which = 1
                ctx.set(dut.start, 1)             # accepted at this edge
                await ctx.tick()
                ctx.set(dut.start, 0)
                assert ctx.get(dut.busy) == 1 and ctx.get(dut.done) == 0
                continue
            rec = take(ctx, dut)
            if rec:
                out["runs"][which].append(rec)
            await ctx.tick()
            if which == 1 and ctx.get(dut.done):
                break
        else:
            raise AssertionError("second run did not finish")
    simulate(dut, bench)
    assert out["done_cycles"] == 1
    assert out["runs"][0] == model(grid, q, run1)
    assert out["runs"][1] == model(grid, q, run2, start2)


@pytest.mark.parametrize("when", ["last_transfer", "last_record_waiting"])
def test_start_at_the_end_of_a_run_is_ignored(when):
    """busy is 1 until the last record is taken: a start in the cycle of that transfer, or
    in the cycles the last record waits for the consumer, is ignored -- done follows and
    stays, no new run begins."""
    grid = parse_map("STE")
    right = 1
    q = q_for_actions(grid, 4, right)
    dut = build(pack(grid, q))
    run = RunConfig.make(2, 5)
    out = {"ignored": 0}

    async def bench(ctx, rst):
        await configure_and_start(ctx, dut, run, grid.start, ready=1)
        records = []
        waited = 0
        for _ in range(40):
            last = bool(ctx.get(dut.results.valid)) and \
                ctx.get(dut.results.payload).episode == run.episodes - 1
            ready = 1
            if when == "last_record_waiting" and last and waited < 5:
                ready = 0
                waited += 1
            ctx.set(dut.results.ready, ready)
            ctx.set(dut.start, int(last))          # start while the last record is out
            out["ignored"] += last
            rec = take(ctx, dut)
            if rec:
                records.append(rec)
            assert ctx.get(dut.busy) == 1
            await ctx.tick()
            ctx.set(dut.start, 0)
            if rec and last:
                break
        else:
            raise AssertionError("no last record")
        for _ in range(10):
            assert ctx.get(dut.done) == 1 and ctx.get(dut.busy) == 0
            assert ctx.get(dut.results.valid) == 0 and ctx.get(dut.trace.valid) == 0
            await ctx.tick()
        out["records"] = records
    simulate(dut, bench)
    assert out["records"] == model(grid, q, run)
    assert out["ignored"] == (1 if when == "last_transfer" else 6)


# --- the largest episode count -------------------------------------------------------------------

@pytest.mark.parametrize("episode_bits,step_bits", [(4, 4), (3, 5), (1, 1), (2, 8)])
def test_maximum_episodes_narrow_counters_truncated(episode_bits, step_bits):
    """2**episode_bits - 1 episodes of 2**step_bits - 1 steps each (bumping into the left wall):
    exact counts, exact cycles, episode fields 0..N-1 in the counter's width."""
    episodes, max_steps = 2 ** episode_bits - 1, 2 ** step_bits - 1
    grid = parse_map("TTT\nSTT\nTTE")
    q = q_for_actions(grid, 4, 0)
    run = RunConfig.make(episodes, max_steps, episode_bits=episode_bits, step_bits=step_bits)
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run)
    assert records == [Record(i, Tile.S, max_steps, 0)
                       for i in range(episodes)]
    assert records == model(grid, q, run)
    assert cycles == episodes * max_steps + 2


@pytest.mark.parametrize("ready", [None, 0.4], ids=["ready", "stalling"])
def test_maximum_episodes_4_bit_stochastic(ready):
    grid = random_map(4, 4, np.random.default_rng(61))
    q = random_q(grid, 8, 61)
    run = RunConfig.make(15, 15, epsilon=30000, seed=61, slippery=True, episode_bits=4, step_bits=4)
    trace = []
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run, ready=ready, trace=trace)
    want_trace = []
    assert records == model(grid, q, run, trace=want_trace)
    assert [r.episode for r in records] == list(range(15))
    assert [tuple(t) for t in trace] == [astuple(s) for s in want_trace]
    steps = sum(r.steps for r in records)
    assert cycles == steps + 2 if ready is None else cycles >= steps + 2


def test_maximum_episodes_8_bit_few_steps_stalling():
    """255 episodes of up to 3 steps on a map with obstacles and a goal, with a consumer that
    is ready one cycle in three (test_top runs 255 one-step episodes with an always-ready one)."""
    grid = parse_map("STT\nTOE\nTTT")
    q = random_q(grid, 4, 71)
    run = RunConfig.make(255, 3, epsilon=40000, seed=71, slippery=True)
    assert (run.episode_bits, run.step_bits) == (8, 8)
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run,
                                        ready=[False, False, True])
    want = model(grid, q, run)
    assert records == want
    assert [r.episode for r in records] == list(range(255))
    assert {r.last_tile.name for r in records} >= {"O", "E"}
    assert cycles >= sum(r.steps for r in want) + 2
