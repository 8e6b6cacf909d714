# amaranth: UnusedElaboratable=no
"""Walls and exploring starts (docs/spec.md sections 11.1, 11.2) on the thesis top, against the software
model (sw.model.run): records, traces and cycles (steps + 2 + draws), on hand-worked maps and random ones."""

from dataclasses import astuple

import numpy as np
import pytest
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

import gateware.tops
from gateware import QAccelerator
from gateware.tops.thesis import top_features
from qaccel.backends.amaranth.inference import CLOCK_PERIOD, run_job, simulate_amaranth
from qaccel.backends.tops import check_top, run_start
from qaccel.errors import UserError
from qaccel.maps import parse_map, random_map
from qaccel.maps.starts import exploring_start
from qaccel.pack import pack
from qaccel.prng import START_DRAWS, xorshift32
from qaccel.record import Record
from qaccel.runconfig import RunConfig
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q

LEFT, RIGHT, UP, DOWN = range(4)          # 4-action codes (docs/spec.md section 3)
DOWN_RIGHT = 5                            # 8-action code


def draws_of(grid, records, seed):
    """The exploring starts' draws of a run whose records are ``records`` (the PRNG replayed: section 11.2
    draws, then one advance per step), by the contract's exploring_start."""
    x, total = seed, 0
    for rec in records:
        x, _, draws = exploring_start(x, grid)
        total += draws
        for _ in range(rec.steps):
            x = xorshift32(x)
    return total


def check(grid, q, episodes, max_steps, epsilon=0, seed=1, slippery=False, starts="fixed", ecc="none"):
    """The thesis top against the model: equal records and traces, cycles = steps + 2 (+ draws)."""
    run = RunConfig.make(episodes, max_steps, epsilon, seed, slippery, starts=starts, ecc=ecc)
    image = pack(grid, q)
    trace, want_trace = [], []
    records, cycles = simulate_amaranth(image, run_start(grid, image, run), run, trace=trace)
    want = model_run(grid, q, episodes, max_steps, epsilon, seed, slippery, trace=want_trace, starts=starts)
    assert records == want
    assert [tuple(t) for t in trace] == [astuple(s) for s in want_trace]
    draws = draws_of(grid, want, seed) if starts == "random" else 0
    assert cycles == sum(r.steps for r in want) + 2 + draws
    return records, trace, cycles


# --- hand-worked walls ------------------------------------------------------------------------------

def test_corridor_with_a_wall_blocks_and_the_step_counts():
    """S T W E, always right: one move, then the wall blocks every step until the limit (tile T)."""
    grid = parse_map("STWE")
    records, trace, cycles = check(grid, q_for_actions(grid, 4, RIGHT), 2, 5)
    assert records == [Record(0, Tile.T, 5, 0), Record(1, Tile.T, 5, 0)]
    assert [(t.a, t.b) for t in trace[:5]] == [(0, 1)] * 5
    assert cycles == 12


def test_goal_behind_a_wall_is_never_reached_and_the_tile_is_the_start():
    """S W E, right: blocked from the first step; the agent stays on S, so the record says S."""
    grid = parse_map("SWE")
    records, trace, _ = check(grid, q_for_actions(grid, 4, RIGHT), 1, 4)
    assert records == [Record(0, Tile.S, 4, 0)]
    assert {(t.a, t.b, t.tile) for t in trace} == {(0, 0, Tile.S)}


def test_dead_end_and_the_way_round():
    """A pocket: right from S into T, then right again into W (dead end, truncated on T); with down
    from the pocket the agent reaches E below it."""
    grid = parse_map("STW\nWTW\nWEW")
    assert check(grid, q_for_actions(grid, 4, RIGHT), 1, 6)[0] == [Record(0, Tile.T, 6, 0)]
    acts = [RIGHT, DOWN, 0, 0, DOWN, 0, 0, 0, 0]
    assert check(grid, q_for_actions(grid, 4, acts), 3, 6)[0] == [Record(i, Tile.E, 3, 1) for i in range(3)]


def test_two_cell_maps_edge_and_goal():
    """1 x 2: SE reached in one step; a bump at the edge stays on S. Walls present: SE over a W row."""
    grid = parse_map("SE\nWW")
    assert check(grid, q_for_actions(grid, 4, RIGHT), 2, 3)[0] == [Record(0, Tile.E, 1, 1), Record(1, Tile.E, 1, 1)]
    assert check(grid, q_for_actions(grid, 4, LEFT), 1, 3)[0] == [Record(0, Tile.S, 3, 0)]
    assert check(grid, q_for_actions(grid, 4, DOWN), 1, 2)[0] == [Record(0, Tile.S, 2, 0)]   # into a wall


def test_eight_actions_diagonal_between_two_walls_is_not_blocked():
    """Only the target decides: down-right from S between the walls (0,1) and (1,0) lands on E."""
    grid = parse_map("SW\nWE")
    records, trace, _ = check(grid, q_for_actions(grid, 8, DOWN_RIGHT), 2, 4)
    assert records == [Record(0, Tile.E, 1, 1), Record(1, Tile.E, 1, 1)]
    grid = parse_map("SW\nTW\nTE")   # down-right onto a wall: blocked
    assert check(grid, q_for_actions(grid, 8, DOWN_RIGHT), 1, 3)[0] == [Record(0, Tile.S, 3, 0)]


def test_walls_with_epsilon_slip_and_a_memory_code():
    grid = parse_map("STTWT\nTWTTT\nTWEWT\nTTTWO")
    q = random_q(grid, 4, 3)
    check(grid, q, 8, 20, epsilon=20000, seed=99, slippery=True)
    check(grid, q, 4, 20, epsilon=20000, seed=7, ecc="secded")


def test_a_write_to_the_start_cell_in_the_start_cycle_is_seen():
    """docs/spec.md section 6.1: a write in the cycle of an accepted start is seen by the run. The
    start's tile (read while idle) takes it: T written over S makes the bumping agent's record T."""
    grid = parse_map("STW\nWWE")
    image = pack(grid, q_for_actions(grid, 4, UP))
    dut = QAccelerator.from_image(image, trace=False)
    run = RunConfig.make(1, 3)
    out = {}

    async def bench(ctx):
        ctx.set(dut.env_wr.en, 1)
        ctx.set(dut.env_wr.addr, image.memmap.address(0, 0))
        ctx.set(dut.env_wr.data, int(Tile.T))
        out["records"], _ = await run_job(ctx, dut, (0, 0), run)   # the write is in cycle 0

    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    sim.add_testbench(bench)
    sim.run()
    assert out["records"] == [Record(0, Tile.T, 3, 0)]


# --- exploring starts -------------------------------------------------------------------------------

def test_exploring_starts_with_and_without_walls():
    for text in ("TTTT\nTOTE\nSTTT", "TWTW\nWTET\nTTWT"):
        grid = parse_map(text, random_starts=True)    # the second has no S
        q = random_q(grid, 4, 11)
        check(grid, q, 12, 10, seed=5, starts="random")
        check(grid, q, 6, 10, epsilon=30000, seed=123, slippery=True, starts="random")


def test_sixteen_failed_draws_take_the_fallback_cell():
    """One free cell in 16 x 16 of walls: most episodes draw 16 times and start on the first free cell,
    which the backend puts on start_a/start_b. Left bumps at the edge: every record is its tile, S."""
    rows = ["W" * 16 for _ in range(16)]
    rows[9] = "S" + "W" * 14 + "E"
    grid = parse_map("\n".join(rows), random_starts=True)
    x, cell, draws = exploring_start(3, grid)
    assert (cell, draws) == ((9, 0), START_DRAWS)                # the case under test happens
    records, trace, cycles = check(grid, q_for_actions(grid, 4, LEFT), 4, 2, seed=3, starts="random")
    assert records == [Record(i, Tile.S, 2, 0) for i in range(4)]
    assert cycles == 8 + 2 + 4 * START_DRAWS
    assert {(t.a, t.b) for t in trace} == {(9, 0)}


def test_the_random_starts_design_runs_fixed_starts_too():
    """Built with random_starts=True, a run with the input 0 is section 4's; and dynamic=False keeps a PRNG."""
    grid = parse_map("TWTS\nTTTE")
    q = random_q(grid, 4, 2)
    image = pack(grid, q)
    run = RunConfig.make(3, 6)
    for dynamic in (True, False):
        dut = QAccelerator.from_image(image, trace=False, dynamic=dynamic, random_starts=True)
        out = {}

        async def bench(ctx, dut=dut, out=out):
            out["fixed"] = await run_job(ctx, dut, grid.start, run)
            out["random"] = await run_job(ctx, dut, grid.first_free(), RunConfig.make(3, 6, seed=9, starts="random"))

        sim = Simulator(dut)
        sim.add_clock(CLOCK_PERIOD)
        sim.add_testbench(bench)
        sim.run()
        want = model_run(grid, q, 3, 6)
        assert out["fixed"] == (want, sum(r.steps for r in want) + 2)
        want = model_run(grid, q, 3, 6, seed=9, starts="random")
        assert out["random"][0] == want
        assert out["random"][1] == sum(r.steps for r in want) + 2 + draws_of(grid, want, 9)


@settings(max_examples=40, deadline=None)
@given(rows=st.integers(1, 6), cols=st.integers(2, 6), n_actions=st.sampled_from([4, 8]),
       density=st.floats(0.0, 0.5), seed=st.integers(1, 2 ** 32 - 1), map_seed=st.integers(0, 2 ** 16),
       epsilon=st.sampled_from([0, 12000, 65535]), slippery=st.booleans(), starts=st.sampled_from(["fixed", "random"]))
def test_random_wall_maps_against_the_model(rows, cols, n_actions, density, seed, map_seed, epsilon, slippery, starts):
    grid = random_map(rows, cols, np.random.default_rng(map_seed), density, obstacle=Tile.W)
    check(grid, random_q(grid, n_actions, map_seed), 5, rows * cols + 2, epsilon, seed, slippery, starts)


# --- what a top states ------------------------------------------------------------------------------

class _Unstated(QAccelerator):
    """A subclass that states no features (as a top with its own datapath would before it runs them)."""


def test_a_top_states_its_own_features(monkeypatch):
    assert top_features(QAccelerator) == {"walls", "random_starts"}
    assert top_features(_Unstated) == frozenset()
    with pytest.raises(ValueError, match="walls"):
        _Unstated(2, 2, 4, 14, walls=True)
    with pytest.raises(ValueError, match="random_starts"):
        _Unstated(2, 2, 4, 14, random_starts=True)
    _Unstated(2, 2, 4, 14)                                        # sections 4-10: fine
    monkeypatch.setitem(gateware.tops.TOPS, "pipelined", _Unstated)
    with pytest.raises(UserError, match="--arch pipelined: .*walls"):
        check_top("pipelined", 1, walls=True)
    check_top("thesis", 1, walls=True, random_starts=True)


def test_a_wall_free_design_is_unchanged_by_the_new_parameters():
    """walls=False and random_starts=False (the defaults) are the design of sections 4-10, port for port."""
    grid = parse_map("STTE\nTOTT")
    image = pack(grid, random_q(grid, 4, 1))
    plain = QAccelerator.from_image(image, trace=False)
    assert (plain.walls, plain.has_random_starts, plain.tile_bits) == (False, False, 2)
    assert "random_starts" not in plain.signature.members
    walls = QAccelerator.from_image(pack(parse_map("STWE"), random_q(parse_map("STWE"), 4, 1)), random_starts=True)
    assert walls.walls and walls.has_random_starts and "random_starts" in walls.signature.members
    assert walls.signature.members["env_wr"].signature.members["data"].shape == 3
