# amaranth: UnusedElaboratable=no
"""The accelerator top against the software reference model (sw.model), record for record and step by step."""

import re
from dataclasses import astuple

import numpy as np
import pytest
from amaranth.back import verilog
from amaranth.hdl import Module
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware import TOPS, QAccelerator
from gateware.blocks.comparator import EqualityComparator
from gateware.blocks.coord_unit import CoordUnit
from gateware.tops import Blocks
from qaccel.record import Record
from qaccel.maps import load_map, parse_map, random_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import ARCHS, RUN_LATENCY, RunConfig
from qaccel.backends.amaranth.inference import (load_image, run_job, simulate_amaranth,
                                 simulate_amaranth_jobs)
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q

TABLE_3_1 = [(4, 4), (8, 8), (16, 16), (32, 32)]
ODD = [(1, 7), (1, 32), (7, 1), (32, 1), (5, 7), (11, 11), (10, 15), (1, 2), (2, 1), (3, 3)]




def check(grid, q, episodes, max_steps, epsilon=0, seed=1, slippery=False, ready=None, arch="thesis"):
    """Run the gateware (the top of ``arch``) and the model; assert equal records and traces and
    the docs/spec.md section 8.2 cycle count; return (records, cycles)."""
    run = RunConfig.make(episodes, max_steps, epsilon, seed, slippery, arch=arch)
    trace = []
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run, ready=ready, trace=trace)
    want_trace = []
    want = model_run(grid, q, episodes, max_steps, epsilon, seed, slippery, trace=want_trace)
    assert records == want
    assert [tuple(t) for t in trace] == [astuple(s) for s in want_trace]
    steps = sum(r.steps for r in want)
    if ready is None:
        assert cycles == steps + RUN_LATENCY[arch]
    else:
        assert cycles >= steps + RUN_LATENCY[arch]
    return records, cycles


# --- hand-worked cases ---------------------------------------------------------------------------

def test_thesis_fig_3_9_deterministic():
    """The Fig 3.9 table's greedy action at the start (0,0) is left: a bump, forever (DESIGN notes)."""
    grid = load_map("thesis4x4")
    q = from_gymnasium(FIG_3_9_GYM)
    records, cycles = check(grid, q, 5, 100)
    assert records == [Record(i, Tile.S, 100, 0) for i in range(5)]
    assert cycles == 502


def test_hand_worked_goal_obstacle_and_limit():
    right = 1
    grid = parse_map("STTE")
    assert check(grid, q_for_actions(grid, 4, right), 2, 10)[0] == [
        Record(0, Tile.E, 3, 1),
        Record(1, Tile.E, 3, 1)]
    grid = parse_map("STOE")
    assert check(grid, q_for_actions(grid, 4, right), 1, 10)[0] == [
        Record(0, Tile.O, 2, 0)]
    grid = parse_map("STTE")
    assert check(grid, q_for_actions(grid, 4, right), 1, 2)[0] == [
        Record(0, Tile.T, 2, 0)]
    # 8 actions: down-right along the diagonal of a 3x3.
    grid = parse_map("STT\nTTT\nTTE")
    assert check(grid, q_for_actions(grid, 8, 5), 1, 9)[0] == [
        Record(0, Tile.E, 2, 1)]


# --- random maps and tables against the model -------------------------------------------------------

@st.composite
def cases(draw, sizes=TABLE_3_1 + ODD):
    rows, cols = draw(st.sampled_from(sizes))
    n = draw(st.sampled_from([4, 8]))
    grid = random_map(rows, cols, np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1))))
    free = [(a, b) for a in range(rows) for b in range(cols) if grid.tiles[a, b] in (Tile.S, Tile.T)]
    edge = [(a, b) for a, b in free if a in (0, rows - 1) or b in (0, cols - 1)]
    corner = [(a, b) for a, b in edge if a in (0, rows - 1) and b in (0, cols - 1)]
    kind = draw(st.sampled_from(["map", "edge", "corner", "any"]))
    pool = {"map": [grid.start], "edge": edge, "corner": corner, "any": free}[kind] or [grid.start]
    grid = grid.with_start(draw(st.sampled_from(pool)))
    if draw(st.integers(0, 4)) == 0:
        q = q_for_actions(grid, n, draw(st.integers(0, n - 1)))   # walks into a wall and bumps
    else:
        q = random_q(grid, n, draw(st.integers(0, 2 ** 32 - 1)))
    cells = rows * cols
    episodes = draw(st.integers(1, 2 if cells >= 1024 else 4 if cells >= 256 else 6))
    max_steps = draw(st.integers(1, 12 if cells >= 1024 else 255))
    epsilon = draw(st.one_of(st.just(0), st.just(65535), st.integers(0, 65535)))
    slippery = draw(st.booleans())
    seed = draw(st.integers(1, 2 ** 32 - 1))
    return grid, q, episodes, max_steps, epsilon, seed, slippery


@settings(max_examples=100, deadline=None)
@given(cases())
def test_top_equals_model(case):
    check(*case)


@pytest.mark.parametrize("n", [4, 8])
@pytest.mark.parametrize("rows,cols", TABLE_3_1)
@pytest.mark.parametrize("stochastic", [False, True], ids=["deterministic", "stochastic"])
def test_table_3_1_sizes(rows, cols, n, stochastic):
    grid = random_map(rows, cols, np.random.default_rng(rows * 1000 + n))
    q = random_q(grid, n, rows + n)
    steps = 10 if rows == 32 else 60
    if stochastic:
        check(grid, q, 3, steps, epsilon=20000, seed=rows * 7 + n, slippery=True)
    else:
        check(grid, q, 2, steps)


@pytest.mark.parametrize("n", [4, 8])
@pytest.mark.parametrize("rows,cols", ODD)
def test_odd_shapes(rows, cols, n):
    grid = random_map(rows, cols, np.random.default_rng(rows * 100 + cols + n))
    check(grid, random_q(grid, n, 5), 3, 40, epsilon=30000, seed=rows + cols, slippery=n == 4)


@pytest.mark.parametrize("max_steps", [1, 2, 254, 255])
def test_step_limit_up_to_counter_maximum(max_steps):
    """Bump into the left wall forever: every episode is truncated at max_steps."""
    grid = parse_map("TTTT\nSTTT\nTTTT\nTTTE")
    records, _ = check(grid, q_for_actions(grid, 4, 0), 2, max_steps)
    assert records == [Record(i, Tile.S, max_steps, 0) for i in range(2)]


@pytest.mark.parametrize("n", [4, 8])
def test_every_action_from_corners_and_walls(n):
    """Every fixed action from every corner and a cell on each wall of an open 4x5 grid:
    bumps (diagonals as a whole) and moves, one design reloaded between jobs."""
    grid = parse_map("STTTT\nTTTTT\nTTTTT\nTTTTE")
    starts = [(0, 0), (0, 4), (3, 0), (0, 2), (2, 0), (2, 4), (3, 2), (1, 1)]
    jobs, wants, traces = [], [], []
    for action in range(n):
        q = q_for_actions(grid, n, action)
        for start in starts:
            g = grid.with_start(start)
            run = RunConfig.make(2, 4)
            jobs.append((pack(g, q), start, run))
            want_trace = []
            wants.append((model_run(g, q, 2, 4, trace=want_trace), want_trace))
            traces.append([])
    results = simulate_amaranth_jobs(jobs, traces=traces)
    for (records, _), (want, want_trace), tr in zip(results, wants, traces):
        assert records == want
        assert [tuple(t) for t in tr] == [astuple(s) for s in want_trace]


def test_default_counter_width_matches_the_flow():
    from gateware.blocks.counters import DEFAULT_COUNTER_BITS
    from qaccel.runconfig import DEFAULT_COUNTER_BITS as FLOW
    assert DEFAULT_COUNTER_BITS == FLOW == 8


def test_episode_counter_maximum():
    grid = parse_map("STE")
    records, cycles = check(grid, q_for_actions(grid, 4, 0), 255, 1, epsilon=40000, seed=3, slippery=True)
    assert [r.episode for r in records] == list(range(255))
    assert cycles == 255 + 2


def test_widened_counters():
    grid = parse_map("SO\nTE")
    run = RunConfig.make(300, 300, epsilon=65535, seed=11)
    assert (run.episode_bits, run.step_bits) == (9, 9)
    q = random_q(grid, 8, 1)
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run)
    assert records == model_run(grid, q, 300, 300, 65535, 11)


def test_epsilon_extremes():
    grid = random_map(5, 7, np.random.default_rng(4))
    q = random_q(grid, 8, 4)
    for eps in (0, 1, 32768, 65535):
        check(grid, q, 4, 50, epsilon=eps, seed=eps + 1)


# --- backpressure ------------------------------------------------------------------------------

@pytest.mark.parametrize("ready", [0.3, [False, False, False, True], lambda c: (c // 37) % 3 == 0],
                         ids=["random30", "pattern", "bursts"])
def test_stalling_consumer_loses_and_repeats_nothing(ready):
    grid = random_map(4, 4, np.random.default_rng(8))
    q = random_q(grid, 4, 8)
    records, cycles = check(grid, q, 12, 20, epsilon=25000, seed=77, slippery=True, ready=ready)
    assert len(records) == 12


@settings(max_examples=15, deadline=None)
@given(cases(sizes=[(4, 4), (5, 7), (1, 7)]), st.floats(0.05, 0.9))
def test_random_stalls_equal_model(case, p):
    check(*case, ready=p)


def _bench(dut, bench, vcd=None):
    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()


async def _configure(ctx, dut, run, start):
    for sig, val in ((dut.episodes, run.episodes), (dut.max_steps, run.max_steps),
                     (dut.start_a, start[0]), (dut.start_b, start[1]), (dut.epsilon, run.epsilon),
                     (dut.seed, run.seed), (dut.slippery, int(run.slippery))):
        ctx.set(sig, val)


def test_stream_holds_record_while_not_ready():
    """Every step ends an episode (obstacle next door): with ready low the accelerator waits,
    valid stays up, the payload does not change and no step is taken; valid does not depend on ready."""
    grid = parse_map("SOE")
    q = q_for_actions(grid, 4, 1)                      # right, into the obstacle
    image = pack(grid, q)
    dut = QAccelerator.from_image(image)
    run = RunConfig.make(3, 5)

    async def bench(ctx):
        assert ctx.get(dut.busy) == 0 and ctx.get(dut.done) == 0     # after reset
        await _configure(ctx, dut, run, grid.start)
        ctx.set(dut.results.ready, 0)
        ctx.set(dut.start, 1)
        await ctx.tick()
        ctx.set(dut.start, 0)
        assert ctx.get(dut.busy) == 1 and ctx.get(dut.done) == 0
        assert ctx.get(dut.trace.valid) == 1      # first step in the cycle after start
        await ctx.tick()
        held = ctx.get(dut.results.payload)
        assert ctx.get(dut.results.valid) == 1
        for _ in range(20):
            assert ctx.get(dut.trace.valid) == 0  # the next step would end an episode: wait
            ctx.set(dut.results.ready, 1)
            assert ctx.get(dut.results.valid) == 1
            ctx.set(dut.results.ready, 0)
            await ctx.tick()
            assert ctx.get(dut.results.valid) == 1
            assert ctx.get(dut.results.payload) == held
        assert (held.episode, held.last_tile, held.steps, held.reward) == (0, Tile.O, 1, 0)
        got = []
        ctx.set(dut.results.ready, 1)
        for _ in range(10):
            if ctx.get(dut.results.valid):
                p = ctx.get(dut.results.payload)
                got.append((p.episode, p.last_tile, p.steps, p.reward))
            await ctx.tick()
        assert got == [(0, 2, 1, 0), (1, 2, 1, 0), (2, 2, 1, 0)]
        assert ctx.get(dut.busy) == 0 and ctx.get(dut.done) == 1
    _bench(dut, bench)


# --- status: busy, done, writes and start while busy ---------------------------------------------

def try_writes_and_start(ctx, dut, cycle, word_bits):
    """Drive, for a busy cycle ``cycle``, a write to both memories of a 16-cell map and a start
    every third cycle (all of them to be ignored)."""
    ctx.set(dut.env_wr.en, 1)
    ctx.set(dut.env_wr.addr, cycle % 16)
    ctx.set(dut.env_wr.data, int(Tile.E))
    ctx.set(dut.policy_wr.en, 1)
    ctx.set(dut.policy_wr.addr, (cycle * 5) % 16)
    ctx.set(dut.policy_wr.data, cycle % (1 << word_bits))
    ctx.set(dut.start, cycle % 3 == 0)


@pytest.mark.parametrize("arch", ARCHS)
def test_writes_and_start_while_busy_are_ignored(arch):
    grid = random_map(4, 4, np.random.default_rng(21))
    q = random_q(grid, 4, 21)
    other = random_map(4, 4, np.random.default_rng(22))
    q_other = random_q(other, 4, 22)
    image, image_other = pack(grid, q), pack(other, q_other)
    dut = TOPS[arch].from_image(image)
    run = RunConfig.make(4, 30, epsilon=10000, seed=5, slippery=True, arch=arch)
    want = model_run(grid, q, 4, 30, 10000, 5, True)
    want_other = model_run(other, q_other, 4, 30, 10000, 5, True)
    out = {}

    async def bench(ctx):
        await _configure(ctx, dut, run, grid.start)
        ctx.set(dut.results.ready, 1)
        ctx.set(dut.start, 1)
        await ctx.tick()
        ctx.set(dut.start, 0)
        records = []
        cycle = 1
        while not ctx.get(dut.done):
            busy = ctx.get(dut.busy)
            assert busy
            # Try to overwrite both SRAMs and to restart with another configuration.
            try_writes_and_start(ctx, dut, cycle, image.word_bits)
            ctx.set(dut.episodes, 1)
            ctx.set(dut.seed, 999)
            if ctx.get(dut.results.valid):
                p = ctx.get(dut.results.payload)
                records.append(Record(p.episode, Tile(p.last_tile), p.steps, p.reward))
            await ctx.tick()
            cycle += 1
            assert cycle < 200
        for sig in (dut.env_wr.en, dut.policy_wr.en, dut.start):
            ctx.set(sig, 0)
        out["busy_run"] = records
        assert ctx.get(dut.wr_ignored) == 1 and ctx.get(dut.busy) == 0
        # Nothing was written: the same run again gives the same records; start clears the flag.
        out["again"] = await run_job(ctx, dut, grid.start, run)
        assert ctx.get(dut.wr_ignored) == 0
        # Idle writes are taken.
        await load_image(ctx, dut, image_other)
        assert ctx.get(dut.wr_ignored) == 0
        out["other"] = await run_job(ctx, dut, other.start, run)
    _bench(dut, bench)
    assert out["busy_run"] == want
    assert out["again"][0] == want
    assert out["other"][0] == want_other


def test_write_in_start_cycle_is_seen_by_first_step():
    """Documented edge case: the accelerator is idle in the cycle start is sampled, so a write then is stored."""
    grid = parse_map("STE")
    q = q_for_actions(grid, 4, 1)                      # right: T then E
    image = pack(grid, q)
    dut = QAccelerator.from_image(image)
    run = RunConfig.make(1, 5)
    mm = image.memmap

    async def bench(ctx):
        await _configure(ctx, dut, run, grid.start)
        ctx.set(dut.results.ready, 1)
        ctx.set(dut.env_wr.addr, mm.address(0, 1))
        ctx.set(dut.env_wr.data, int(Tile.O))
        ctx.set(dut.env_wr.en, 1)
        ctx.set(dut.start, 1)
        await ctx.tick()
        ctx.set(dut.start, 0)
        ctx.set(dut.env_wr.en, 0)
        assert ctx.get(dut.trace.valid) and ctx.get(dut.trace.tile) == Tile.O
    _bench(dut, bench)


# --- reload through the write ports ----------------------------------------------------------------

@pytest.mark.parametrize("rows,cols,n", [(5, 7, 4), (4, 4, 8)])
def test_reload_between_runs(rows, cols, n):
    jobs, wants = [], []
    for k in range(3):
        grid = random_map(rows, cols, np.random.default_rng(100 + k))
        q = random_q(grid, n, 200 + k)
        run = RunConfig.make(3 + k, 25, epsilon=(0, 30000, 65535)[k], seed=k + 1, slippery=k == 1)
        jobs.append((pack(grid, q), grid.start, run))
        wants.append(model_run(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery))
    jobs.append(jobs[0])                          # and back to the first image
    wants.append(wants[0])
    traces = [[] for _ in jobs]
    results = simulate_amaranth_jobs(jobs, traces=traces)
    for (records, cycles), want, tr in zip(results, wants, traces):
        assert records == want
        assert cycles == sum(r.steps for r in want) + 2
        assert len(tr) == sum(r.steps for r in want)


def test_reload_rejects_other_geometry():
    g1 = random_map(4, 4, np.random.default_rng(1))
    g2 = random_map(4, 5, np.random.default_rng(1))
    run = RunConfig.make(1, 5)
    jobs = [(pack(g1, random_q(g1, 4, 1)), g1.start, run), (pack(g2, random_q(g2, 4, 1)), g2.start, run)]
    with pytest.raises(ValueError, match="does not fit"):
        simulate_amaranth_jobs(jobs)


# --- waveform and netlist structure -------------------------------------------------------------

def test_vcd_is_written_and_parses(tmp_path):
    grid = load_map("thesis4x4")
    q = random_q(grid, 4, 3)
    path = tmp_path / "run.vcd"
    run = RunConfig.make(2, 10, epsilon=30000, seed=9)
    records, _ = simulate_amaranth(pack(grid, q), grid.start, run, vcd=path)
    assert records == model_run(grid, q, 2, 10, 30000, 9)
    text = path.read_text()
    header, sep, body = text.partition("$enddefinitions $end")
    assert sep
    assert re.search(r"^\$timescale\s+\S+.*\$end", header, re.M)
    names = re.findall(r"^\$var\s+\w+\s+(\d+)\s+(\S+)\s+(\S+)", header, re.M)
    assert names and {"clk", "busy", "done", "start"} <= {n for _, _, n in names}
    ids = {i for _, i, _ in names}
    times = [int(t) for t in re.findall(r"^#(\d+)$", body, re.M)]
    assert len(times) > 20 and times == sorted(times)
    changes = re.findall(r"^(?:[01xz](\S+)|b[01xz]+ (\S+))$", body, re.M)
    assert changes and all((a or b) in ids for a, b in changes)


def test_verilog_keeps_one_module_per_block():
    image = pack(load_map("thesis4x4"), from_gymnasium(FIG_3_9_GYM))
    text = verilog.convert(QAccelerator.from_image(image, trace=False), name="qaccel")
    modules = set(re.findall(r"^module \\?([^\s(]+)", text, re.M))
    for block in ("env_sram", "action_sram", "prng", "policy", "slip", "coord_unit", "step_counter",
                  "episode_counter", "cmp_obstacle", "cmp_goal", "cmp_step_limit", "cmp_last_episode"):
        assert f"qaccel.{block}" in modules, block


def test_signature_is_the_datasheet():
    image = pack(load_map("thesis4x4"), from_gymnasium(FIG_3_9_GYM))
    dut = QAccelerator.from_image(image)
    members = dut.signature.members
    for name in ("episodes", "max_steps", "start_a", "start_b", "epsilon", "seed", "slippery", "start",
                 "busy", "done", "wr_ignored", "env_wr", "policy_wr", "results", "trace"):
        assert name in members, name
    assert set(dut.record_layout.members) == {"episode", "last_tile", "steps", "reward"}
    assert dut.epsilon.shape().width == 16 and dut.seed.shape().width == 32
    assert "trace" not in QAccelerator.from_image(image, trace=False).signature.members


# --- the blocks hook (verification): a block replaced through ``blocks=`` is the one used ---------

class NeverEqual(EqualityComparator):
    """A broken comparator for the hook tests: ``eq`` is always 0."""

    def elaborate(self, platform):
        m = Module()
        m.d.comb += self.eq.eq(0)
        return m


class StayPut(CoordUnit):
    """A broken CoordUnit for the hook tests: every move bumps (the agent never moves)."""

    def elaborate(self, platform):
        m = Module()
        m.d.comb += [self.ta.eq(self.a), self.tb.eq(self.b), self.bump.eq(1)]
        return m


def run_dut(dut, start, run):
    """The records of one run of ``dut`` (its SRAMs as initialised) from ``start``."""
    out = {}

    async def bench(ctx):
        out["records"], _ = await run_job(ctx, dut, start, run)
    _bench(dut, bench)
    return out["records"]


def test_blocks_hook_replaces_the_goal_comparator():
    """``blocks=`` with a goal comparator that never matches: the agent stays on E to the step limit."""
    grid = parse_map("STE")
    q = q_for_actions(grid, 4, 1)                                 # right: T, then E
    image = pack(grid, q)
    run = RunConfig.make(2, 4)
    want = model_run(grid, q, 2, 4)
    assert want == [Record(i, Tile.E, 2, 1) for i in range(2)]
    assert run_dut(QAccelerator.from_image(image), grid.start, run) == want
    dut = QAccelerator(1, 3, 4, image.value_bits, env_init=image.env, policy_init=image.policy,
                       blocks=Blocks(cmp_goal=NeverEqual))
    assert run_dut(dut, grid.start, run) == [Record(i, Tile.E, 4, 0) for i in range(2)]
    assert type(dut.instances["cmp_goal"]) is NeverEqual
    assert type(dut.instances["cmp_obstacle"]) is EqualityComparator
