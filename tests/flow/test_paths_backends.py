"""The hardware backends on maps with walls and exploring starts (docs/spec.md sections 11.1, 11.2) and
their ``paths`` kind (section 11.4), against the software model (sw.model.run): each start of
``paths`` is one episode of at most L steps from that start, its record the model's and its cells
the model trace's positions (None on ``gate``, whose netlist has no trace port)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.backends.iverilog.inference import gate_netlist
from qaccel.backends.model import run_model
from qaccel.backends.registry import BACKENDS
from qaccel.errors import UserError
from qaccel.maps import parse_map, random_map
from qaccel.maps.starts import exploring_start
from qaccel.pack import pack
from qaccel.prng import xorshift32
from qaccel.record import Record
from qaccel.runconfig import RunConfig
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q

RIGHT, DOWN = 1, 3
HARDWARE = ("amaranth", "iverilog", "gate", "verilator")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache")


def options(name, cache):
    return {"cache": cache} if name == "verilator" else {}


def model_paths(grid, q, starts, max_steps):
    """Per start: the model's one record and the positions of its trace."""
    out = []
    for start in starts:
        trace = []
        [record] = model_run(grid.with_start(start), q, 1, max_steps, trace=trace)
        out.append((record, [(s.a, s.b) for s in trace]))
    return out


def check_paths(name, grid, q, max_steps, cache=None, **extra):
    starts = grid.free_cells()
    got = BACKENDS[name].paths(grid, pack(grid, q), RunConfig.make(1, max_steps), starts,
                               **options(name, cache), **extra)
    want = model_paths(grid, q, starts, max_steps)
    assert [rec for rec, _ in got] == [rec for rec, _ in want]
    if name == "gate":
        assert all(cells is None for _, cells in got)
    else:
        assert [cells for _, cells in got] == [cells for _, cells in want]
    return got


def check_inference(name, grid, q, run, cache=None):
    """Records equal to the model's, cycles = steps + 2 + the exploring starts' draws."""
    records, cycles = BACKENDS[name].inference(grid, q, pack(grid, q), run, **options(name, cache))
    want = run_model(grid, q, run)
    assert records == want
    draws, x = 0, run.seed
    for rec in want if run.starts == "random" else []:
        x, _, d = exploring_start(x, grid)
        draws += d
        for _ in range(rec.steps):
            x = xorshift32(x)
    assert cycles == sum(r.steps for r in want) + 2 + draws


# --- hand-worked paths -------------------------------------------------------------------------------

def test_paths_of_a_corridor_with_a_wall_by_hand():
    """S T W E / T T T T, always right: the top row is blocked at the wall (truncated on T after L
    steps, the cells standing still), the bottom row walks to its edge and bumps there."""
    grid = parse_map("STWE\nTTTT")
    got = check_paths("amaranth", grid, q_for_actions(grid, 4, RIGHT), 4)
    by_start = dict(zip(grid.free_cells(), got))
    assert by_start[(0, 0)] == (Record(0, Tile.T, 4, 0), [(0, 1)] * 4)
    assert by_start[(0, 1)] == (Record(0, Tile.T, 4, 0), [(0, 1)] * 4)
    assert by_start[(1, 1)] == (Record(0, Tile.T, 4, 0), [(1, 2), (1, 3), (1, 3), (1, 3)])


def test_paths_reach_the_goal_round_a_wall_on_every_hardware_backend(cache, tmp_path):
    """Down then right round a wall: from every free cell the goal in the corner, 8 actions."""
    grid = parse_map("STW\nTWT\nTTE")
    acts = [DOWN * 2, DOWN * 2, 0, DOWN * 2, 0, DOWN * 2, 4, 4, 0]   # 8-action codes: 6 down, 4 right
    q = q_for_actions(grid, 8, acts)
    for name in HARDWARE:
        extra = {"netlist": gate_netlist(pack(grid, q), RunConfig.make(1, 9), tmp_path / "synth")} if name == "gate" else {}
        got = check_paths(name, grid, q, 9, cache, **extra)
        assert got[0][0] == Record(0, Tile.E, 4, 1)


@settings(max_examples=12, deadline=None)
@given(rows=st.integers(1, 6), cols=st.integers(2, 6), n_actions=st.sampled_from([4, 8]),
       density=st.floats(0.0, 0.5), map_seed=st.integers(0, 2 ** 16))
def test_paths_of_random_wall_maps_on_amaranth(rows, cols, n_actions, density, map_seed):
    grid = random_map(rows, cols, np.random.default_rng(map_seed), density, obstacle=Tile.W)
    check_paths("amaranth", grid, random_q(grid, n_actions, map_seed), rows * cols)


def test_paths_of_a_random_wall_map_on_the_verilog_backends(cache):
    grid = random_map(6, 7, np.random.default_rng(21), 0.3, obstacle=Tile.W)
    for name in ("iverilog", "verilator"):
        check_paths(name, grid, random_q(grid, 8, 21), 42, cache)


# --- inference with walls and exploring starts --------------------------------------------------------

@pytest.mark.parametrize("name", ["iverilog", "verilator"])
def test_walls_and_exploring_starts_on_the_verilog_backends(name, cache):
    grid = random_map(5, 6, np.random.default_rng(8), 0.3, obstacle=Tile.W)
    q = random_q(grid, 4, 8)
    for starts in ("fixed", "random"):
        check_inference(name, grid, q, RunConfig.make(9, 15, 12000, 31, True, starts=starts), cache)


def test_a_map_over_32x32_on_verilator(cache):
    """docs/spec.md section 11.6: verilator holds maps beyond 32 x 32 (loaded through the write ports)."""
    grid = random_map(40, 36, np.random.default_rng(3), 0.2, obstacle=Tile.W)
    q = random_q(grid, 4, 3)
    check_inference("verilator", grid, q, RunConfig.make(6, 300, 4000, 17, starts="random"), cache)


def test_what_each_backend_refuses():
    big = random_map(40, 40, np.random.default_rng(0), 0.1, obstacle=Tile.W)
    for name in ("amaranth", "iverilog", "gate"):
        with pytest.raises(UserError, match="40x40.*at most 32x32"):
            BACKENDS[name].check("inference", big)
    BACKENDS["verilator"].check("inference", big, starts="random")
    BACKENDS["verilator"].check("paths", big)
    with pytest.raises(UserError, match="eight runs hold at most 32x32"):
        BACKENDS["verilator"].check("eight", big)
    small = parse_map("STWE")
    for name in HARDWARE:
        BACKENDS[name].check("inference", small, starts="random")
        BACKENDS[name].check("paths", small)
        with pytest.raises(UserError, match="--starts random"):
            BACKENDS[name].check("paths", small, starts="random")
