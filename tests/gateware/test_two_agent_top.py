# amaranth: UnusedElaboratable=no
"""Two agents on one pipelined datapath (docs/spec.md section 4.3): every agent's records equal the model's
run with its seed, and the cycle count is the documented one."""

import numpy as np
import pytest
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware import TwoAgentAccelerator
from gateware.blocks.coord_unit import CoordUnit
from gateware.tops import Blocks, TwoAgentBlocks
from qaccel.maps import parse_map, random_map
from qaccel.pack import pack
from qaccel.prng import AGENT_SEED_XOR, agent_seed
from qaccel.record import Record
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import run_job, simulate_amaranth, simulate_amaranth_jobs
from qaccel.runs.inference import run_model
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q
from test_pipelined_top import records_after_a_write_in_the_start_cycle
from test_top import TABLE_3_1, StayPut, cases, run_dut, try_writes_and_start


def check(grid, q, episodes, max_steps, epsilon=0, seed=1, slippery=False, ready=None):
    run = RunConfig.make(episodes, max_steps, epsilon, seed, slippery, arch="pipelined", agents=2)
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run, ready=ready)
    # Independent expectation: two one-agent model runs, seeded as docs/spec.md section 4.3 says.
    want = []
    for agent, s in enumerate((seed, (seed ^ 0x9E3779B9) or 0x9E3779B9)):
        want += [Record(r.episode, r.last_tile, r.steps, r.reward, agent)
                 for r in model_run(grid, q, episodes, max_steps, epsilon, s, slippery)]
    assert records == want
    n0 = sum(r.steps for r in want if r.agent == 0)
    n1 = sum(r.steps for r in want if r.agent == 1)
    if ready is None:
        assert cycles == max(2 * n0 + 9, 2 * n1 + 10)
    else:
        assert cycles >= max(2 * n0 + 9, 2 * n1 + 10)
    return records, cycles


def test_agent_seeds():
    assert agent_seed(5, 0) == 5 and agent_seed(5, 1) == 5 ^ 0x9E3779B9
    assert agent_seed(AGENT_SEED_XOR, 1) == AGENT_SEED_XOR  # seed ^ C == 0 -> C, never 0


@settings(max_examples=60, deadline=None)
@given(cases())
def test_two_agents_equal_the_model(case):
    check(*case)


@settings(max_examples=15, deadline=None)
@given(cases(sizes=[(4, 4), (5, 7), (1, 7)]), st.floats(0.05, 0.9))
def test_two_agents_random_stalls(case, p):
    check(*case, ready=p)


@pytest.mark.parametrize("n", [4, 8])
@pytest.mark.parametrize("rows,cols", TABLE_3_1)
def test_two_agents_table_3_1_sizes(rows, cols, n):
    grid = random_map(rows, cols, np.random.default_rng(rows * 1000 + n))
    check(grid, random_q(grid, n, rows + n), 3, 10 if rows == 32 else 60, epsilon=20000, seed=rows * 7 + n,
          slippery=True)


def test_agent_1_seed_that_would_be_zero():
    grid = random_map(4, 4, np.random.default_rng(2))
    check(grid, random_q(grid, 4, 2), 20, 30, epsilon=30000, seed=AGENT_SEED_XOR, slippery=True)


@pytest.mark.parametrize("max_steps", [1, 2, 255])
def test_two_agents_step_limit(max_steps):
    grid = parse_map("TTTT\nSTTT\nTTTT\nTTTE")
    records, _ = check(grid, q_for_actions(grid, 4, 0), 2, max_steps)
    assert records == [Record(i, Tile.S, max_steps, 0, a) for a in (0, 1) for i in range(2)]


def test_two_agents_every_step_ends_an_episode():
    grid = parse_map("SE")
    records, _ = check(grid, q_for_actions(grid, 4, 1), 255, 3, epsilon=40000, seed=9, slippery=True)
    assert [r.episode for r in records] == list(range(255)) * 2


def test_two_agents_model_of_the_tools_is_the_same():
    """qaccel.runs.inference.run_model, which every backend comparison uses, agrees with the expectation above."""
    grid = random_map(5, 7, np.random.default_rng(6))
    q = random_q(grid, 8, 6)
    run = RunConfig.make(7, 40, 9000, 77, True, arch="pipelined", agents=2)
    assert run_model(grid, q, run) == check(grid, q, 7, 40, 9000, 77, True)[0]


def test_two_agents_write_in_start_cycle_is_seen():
    grid = parse_map("STE")
    dut = TwoAgentAccelerator.from_image(pack(grid, q_for_actions(grid, 4, 1)), trace=False)
    got = records_after_a_write_in_the_start_cycle(dut, RunConfig.make(1, 5, arch="pipelined", agents=2))
    assert sorted(got) == [(0, 0, int(Tile.O), 1), (1, 0, int(Tile.O), 1)]


@pytest.mark.parametrize("n", [4, 8])
def test_two_agents_jobs_reload_between_runs(n):
    """One design, several maps, tables and start cells loaded through the write ports between runs:
    nothing of a run's start cell (its latched, slipped action) survives into the next."""
    jobs, wants = [], []
    for i in range(4):
        grid = random_map(5, 7, np.random.default_rng(60 + i))
        q = random_q(grid, n, 60 + i)
        run = RunConfig.make(5, 30, epsilon=7000 * i, seed=11 + i, slippery=bool(i % 2), arch="pipelined", agents=2)
        jobs.append((pack(grid, q), grid.start, run))
        want = []
        for agent in (0, 1):
            want += [Record(r.episode, r.last_tile, r.steps, r.reward, agent)
                     for r in model_run(grid, q, 5, 30, 7000 * i, agent_seed(11 + i, agent), bool(i % 2))]
        wants.append(want)
    assert len({grid_start for _, grid_start, _ in jobs}) > 1     # the start cell moves between runs
    results = simulate_amaranth_jobs(jobs, load_first=True)
    assert [r for r, _ in results] == wants


def test_two_agents_need_the_pipelined_top():
    from qaccel.errors import FieldError
    with pytest.raises(FieldError, match="agents"):
        RunConfig.make(1, 1, arch="thesis", agents=2)
    with pytest.raises(FieldError, match="agents"):
        RunConfig.make(1, 1, arch="pipelined", agents=3)


def test_two_agents_ignore_writes_starts_and_new_inputs_while_busy():
    """From the cycle after the start edge on (the load cycle included, where the two agents are set
    up), every input changes in every cycle: writes to both memories, starts, another configuration.
    The run is the one configured at the start edge, nothing is written, wr_ignored is set, and the
    next start clears it (docs/spec.md sections 4.1, 4.3, 6.1)."""
    grid = random_map(4, 4, np.random.default_rng(21))
    q = random_q(grid, 4, 21)
    image = pack(grid, q)
    dut = TwoAgentAccelerator.from_image(image, trace=False)
    run = RunConfig.make(4, 30, epsilon=10000, seed=5, slippery=True, arch="pipelined", agents=2)
    want = [Record(r.episode, r.last_tile, r.steps, r.reward, agent) for agent in (0, 1)
            for r in model_run(grid, q, 4, 30, 10000, agent_seed(5, agent), True)]

    def disturb(ctx, cycle):                     # before the edge that ends cycle ``cycle``
        if cycle == 0:                           # the start edge samples the configured run
            return
        if not ctx.get(dut.busy):                # the run's end: idle writes would be taken
            for sig in (dut.env_wr.en, dut.policy_wr.en, dut.start):
                ctx.set(sig, 0)
            return
        try_writes_and_start(ctx, dut, cycle, image.word_bits)
        # episodes 1 in the load cycle (cycle 1): an agent set up from the inputs would stop after one
        for sig, value in ((dut.episodes, 1 + (cycle + 6) % 7), (dut.max_steps, 1 + cycle % 5), (dut.seed, 999 + cycle),
                           (dut.start_a, cycle % 4), (dut.start_b, (cycle // 4) % 4), (dut.epsilon, cycle % 3),
                           (dut.slippery, cycle % 2)):
            ctx.set(sig, value)

    out = {}

    async def bench(ctx):
        records, _ = await run_job(ctx, dut, grid.start, run, before_cycle=disturb)
        out["busy_run"] = sorted(records, key=lambda r: r.agent)
        out["ignored"] = ctx.get(dut.wr_ignored)
        records, _ = await run_job(ctx, dut, grid.start, run)      # nothing was written: the same run
        out["again"] = sorted(records, key=lambda r: r.agent)
        out["cleared"] = ctx.get(dut.wr_ignored)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert out["busy_run"] == want and out["again"] == want
    assert out["ignored"] == 1 and out["cleared"] == 0


def test_two_agents_blocks_hook_replaces_the_coord_units():
    """``blocks=`` (an :class:`TwoAgentBlocks`) with a CoordUnit that always bumps: every CoordUnit
    is the replaced one, and neither agent leaves S."""
    grid = parse_map("STE")
    q = q_for_actions(grid, 4, 1)                                 # right: T, then E
    image = pack(grid, q)
    run = RunConfig.make(2, 3, arch="pipelined", agents=2)
    want = [Record(i, Tile.E, 2, 1, agent) for agent in (0, 1) for i in range(2)]
    assert sorted(run_dut(TwoAgentAccelerator.from_image(image, trace=False), grid.start, run),
                  key=lambda r: r.agent) == want
    dut = TwoAgentAccelerator(1, 3, 4, image.value_bits, env_init=image.env, policy_init=image.policy,
                                 blocks=TwoAgentBlocks(coord_unit=StayPut))
    assert sorted(run_dut(dut, grid.start, run), key=lambda r: r.agent) == \
        [Record(i, Tile.S, 3, 0, agent) for agent in (0, 1) for i in range(2)]
    assert {name for name, inst in dut.instances.items() if type(inst) is StayPut} == \
        {f"coord_{c}" for c in range(4)} | {f"coord_start_{c}" for c in range(4)}
    assert not any(type(inst) is CoordUnit for inst in dut.instances.values())
    with pytest.raises(TypeError, match="TwoAgentBlocks"):
        TwoAgentAccelerator(1, 3, 4, 2, blocks=Blocks())
