# amaranth: UnusedElaboratable=no
"""The pipelined top (docs/spec.md section 4.2) against the software reference model, record for record
and step by step, with the cases of the thesis top (tests/gateware/test_top.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware import PipelinedAccelerator
from gateware.blocks.coord_unit import CoordUnit
from gateware.tops import Blocks
from qaccel.maps import parse_map, random_map
from qaccel.pack import pack
from qaccel.record import Record
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import simulate_amaranth_jobs
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q
from test_top import ODD, TABLE_3_1, StayPut, _bench, _configure, cases, check, run_dut

ARCH = "pipelined"


@settings(max_examples=80, deadline=None)
@given(cases())
def test_pipelined_top_equals_model(case):
    check(*case, arch=ARCH)


@settings(max_examples=15, deadline=None)
@given(cases(sizes=[(4, 4), (5, 7), (1, 7)]), st.floats(0.05, 0.9))
def test_pipelined_random_stalls_equal_model(case, p):
    check(*case, ready=p, arch=ARCH)


@pytest.mark.parametrize("n", [4, 8])
@pytest.mark.parametrize("rows,cols", TABLE_3_1)
def test_pipelined_table_3_1_sizes(rows, cols, n):
    grid = random_map(rows, cols, np.random.default_rng(rows * 1000 + n))
    q = random_q(grid, n, rows + n)
    check(grid, q, 3, 10 if rows == 32 else 60, epsilon=20000, seed=rows * 7 + n, slippery=True, arch=ARCH)


@pytest.mark.parametrize("rows,cols", ODD[:5])
def test_pipelined_odd_shapes(rows, cols):
    grid = random_map(rows, cols, np.random.default_rng(rows * 100 + cols))
    check(grid, random_q(grid, 8, 5), 3, 40, epsilon=30000, seed=rows + cols, arch=ARCH)


@pytest.mark.parametrize("max_steps", [1, 2, 254, 255])
def test_pipelined_step_limit_up_to_counter_maximum(max_steps):
    """Bump into the left wall forever: every episode is truncated at max_steps (the limit flag is
    computed a step ahead, so 1, 2 and the counter's maximum are its edge cases)."""
    grid = parse_map("TTTT\nSTTT\nTTTT\nTTTE")
    records, _ = check(grid, q_for_actions(grid, 4, 0), 2, max_steps, arch=ARCH)
    assert records == [Record(i, Tile.S, max_steps, 0) for i in range(2)]


def test_pipelined_every_step_ends_an_episode():
    """A start next to the goal: each step ends an episode, so every cycle restarts from the start
    (the start cell's latched action and precomputed move), up to the episode counter's maximum."""
    grid = parse_map("SE")
    records, cycles = check(grid, q_for_actions(grid, 4, 1), 255, 3, arch=ARCH)
    assert records == [Record(i, Tile.E, 1, 1) for i in range(255)]
    assert cycles == 255 + 5


def test_pipelined_jobs_reload_between_runs():
    """One design, several maps loaded through the write ports between runs."""
    jobs, wants = [], []
    for i in range(3):
        grid = random_map(5, 7, np.random.default_rng(40 + i))
        q = random_q(grid, 4, 40 + i)
        run = RunConfig.make(4, 30, epsilon=9000 * i, seed=3 + i, slippery=bool(i % 2), arch=ARCH)
        jobs.append((pack(grid, q), grid.start, run))
        wants.append(model_run(grid, q, 4, 30, 9000 * i, 3 + i, bool(i % 2)))
    results = simulate_amaranth_jobs(jobs, load_first=True)
    assert [r for r, _ in results] == wants


def records_after_a_write_in_the_start_cycle(dut, run, cycles=40):
    """Run ``dut`` (built for map STE, policy right) with a write of O into cell (0, 1) in the
    cycle of the start; return the records ``(agent, episode, last_tile, steps)`` it streams."""
    got = []

    async def bench(ctx):
        await _configure(ctx, dut, run, (0, 0))
        ctx.set(dut.results.ready, 1)
        ctx.set(dut.env_wr.addr, dut.memmap.address(0, 1))
        ctx.set(dut.env_wr.data, int(Tile.O))
        ctx.set(dut.env_wr.en, 1)
        ctx.set(dut.start, 1)
        await ctx.tick()
        ctx.set(dut.start, 0)
        ctx.set(dut.env_wr.en, 0)
        for _ in range(cycles):
            if ctx.get(dut.results.valid):
                p = ctx.get(dut.results.payload)
                got.append((getattr(p, "agent", 0), p.episode, p.last_tile, p.steps))
            await ctx.tick()
    _bench(dut, bench)
    return got


def test_pipelined_write_in_start_cycle_is_seen_by_first_step():
    """docs/spec.md section 6.1: a write in the cycle of an accepted start is stored and seen by the
    run's first step -- the pipelined top reads the start cell only in the cycle after."""
    grid = parse_map("STE")
    dut = PipelinedAccelerator.from_image(pack(grid, q_for_actions(grid, 4, 1)))   # right: T then E
    assert records_after_a_write_in_the_start_cycle(dut, RunConfig.make(1, 5, arch=ARCH)) == \
        [(0, 0, int(Tile.O), 1)]


def test_pipelined_blocks_hook_replaces_the_coord_units():
    """``blocks=`` with a CoordUnit that always bumps: every CoordUnit (from the position and from the
    start) is the replaced one, and the agent never leaves S."""
    grid = parse_map("STE")
    q = q_for_actions(grid, 4, 1)                                 # right: T, then E
    image = pack(grid, q)
    run = RunConfig.make(2, 3, arch=ARCH)
    want = model_run(grid, q, 2, 3)
    assert want == [Record(i, Tile.E, 2, 1) for i in range(2)]
    assert run_dut(PipelinedAccelerator.from_image(image), grid.start, run) == want
    dut = PipelinedAccelerator(1, 3, 4, image.value_bits, env_init=image.env, policy_init=image.policy,
                               blocks=Blocks(coord_unit=StayPut))
    assert run_dut(dut, grid.start, run) == [Record(i, Tile.S, 3, 0) for i in range(2)]
    assert {name for name, inst in dut.instances.items() if type(inst) is StayPut} == \
        {f"coord_{c}" for c in range(4)} | {f"coord_start_{c}" for c in range(4)}
    assert not any(type(inst) is CoordUnit for inst in dut.instances.values())
