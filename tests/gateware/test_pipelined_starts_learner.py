"""``--starts random`` (docs/spec.md 11.2) in the pipelined learner (gateware/learn/pipelined.py with
``random_starts=True``, section 9.9; the draws in gateware/blocks/pipelined_starts.py) against the
fixed-point models: exact mode against sw/learn.py, lagged against sw/lagged.py.

Every amaranth run (:func:`pipelined_timing.check_run`) compares the records, the table, the policy
words, the saturation flag, the writes in step order and every step's cell and actions with the model's
trace -- each episode's start replayed from the seed by :func:`pipelined_timing.episode_starts` -- and
the cycles and stalls with :func:`pipelined_timing.expected_cycles`, which puts each episode's draws
(one a cycle, their number from :func:`qaccel.maps.starts.exploring_start` on the PRNG state the model's
trace implies) before its first step. Hand-worked maps check the draws against the formula of 11.2
worked out here, and cycle counts by hand; Icarus, Verilator and ``qaccel learn`` run it too.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelined_timing import assert_same_run, check_run, episode_starts
from test_pipelined_walls_learner import assert_cli_equals_model, with_rewards

from qaccel.backends.amaranth.inference import run_simulation
from qaccel.backends.amaranth.pipelined_learner import (build_pipelined, learn_pipelined_amaranth,
                                                        pipelined_inputs, read_back_sync, run_pipelined)
from qaccel.backends.iverilog.pipelined_learner import input_widths, learn_pipelined_iverilog
from qaccel.backends.learners import BOARD, BOARD_WALLS, check_learner
from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
from qaccel.board.driver import check_board_learner
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, parse_map, random_map
from qaccel.prng import START_DRAWS, xorshift32
from qaccel.tiles import Tile
from sw.lagged import learn_lagged


def rand(cfg):
    """``cfg`` with ``--starts random``."""
    return replace(cfg, starts="random")


def drawn_cells(seed, rows, cols, count):
    """The cells of the first ``count`` draws from ``seed``, by the formula of docs/spec.md 11.2 written
    out here: the PRNG advances, then a = ((r >> 16) * rows) >> 16, b = ((r & 0xFFFF) * cols) >> 16."""
    out, x = [], seed
    for _ in range(count):
        x = xorshift32(x)
        out.append((((x >> 16) * rows) >> 16, ((x & 0xFFFF) * cols) >> 16))
    return out


def check(grid, cfg, lag, q_init=None, single_port=False):
    """:func:`pipelined_timing.check_run` of a ``--starts random`` run: (hw result, model result, cycles,
    stalls, (starts, draws) per episode)."""
    assert cfg.starts == "random"
    got, want, cycles, stalls, _, _ = check_run(grid, cfg, lag, q_init, single_port)
    trace = []
    learn_lagged(grid, cfg, q_init, lag=lag, trace=trace)
    return got, want, cycles, stalls, episode_starts(grid, cfg, trace)


def one_free_cell(tile="O"):
    """An 8 x 8 map of ``tile`` (O or W) with one free cell, ``S`` at (3, 5), and ``E`` at (0, 0)."""
    rows = [tile * 8] * 8
    rows[0], rows[3] = "E" + tile * 7, tile * 5 + "S" + tile * 2
    return parse_map("\n".join(rows))


# --- hand-worked cases ----------------------------------------------------------------------------

@pytest.mark.parametrize("seed, bad", [(35, Tile.O), (38, Tile.E), (8224, Tile.W)])
@pytest.mark.parametrize("lag", [0, 3, 5])
def test_a_failed_draw_then_a_free_one(seed, bad, lag):
    """On ``SOE / TWT`` the first draw of these seeds lands on an O, an E or the W, the second on the T at
    (1, 0) (worked out below): the one episode (1 step, the limit) starts there. Cycle 0 is the start,
    draw 1 is addressed in cycle 1, draw 2 in cycle 2 (the probe of draw 1), the step is taken in cycle 3
    (draw 2's probe), its end decided in cycle 4. Lagged: done in cycle 4 + S + 2, so 1 + 2 + S + 3 cycles;
    exact: P1 moves on in cycle 4, P2 in 5, P3 writes in 6, the pipeline is empty in 7: 8 cycles."""
    grid = parse_map("SOE\nTWT")
    first, second = drawn_cells(seed, 2, 3, 2)
    assert Tile(int(grid.tiles[first])) == bad and second == (1, 0)
    cfg = rand(LearnConfig.make(1, 1, epsilon_start=0, epsilon_min=0, seed=seed, grid=grid))
    got, want, cycles, stalls, (starts, draws) = check(grid, cfg, lag)
    assert starts == [(1, 0)] and draws == [2] and stalls == 0
    assert cycles == (1 + 2 + lag + 3 if lag else 8)
    # zero table, greedy: action 0 (left) from (1, 0) bumps at the grid's edge; the record is T, 1 step
    assert [(r.last_tile, r.steps) for r in got.records] == [(Tile.T, 1)]
    assert got.q[3, 0] == cfg.r_step * cfg.alpha_q >> 16        # state 3 = (1, 0): alpha * (R_T + 0 - 0)


@pytest.mark.parametrize("tile", ["O", "W"])
@pytest.mark.parametrize("seed, free16", [(1, False), (71, True)])
@pytest.mark.parametrize("lag", [0, 3, 5])
def test_sixteen_draws_on_a_map_with_one_free_cell(seed, free16, lag, tile):
    """:func:`one_free_cell`: from seed 1 none of the first 16 draws is the free cell, so the first
    episode starts at the fallback (start_a, start_b = (3, 5), the start row register), its 16th probe
    an O or a W (not a wall cycle); from seed 71 the 16th draw is it (the RAM's row). O: every move from
    (3, 5) lands on O, 1-step episodes, and lagged nothing stalls: cycles = steps + draws + S + 3. W: every
    move is blocked (a wall cycle each: cycles = steps + walls + draws + S + 3), every episode cut at 4
    steps on S."""
    grid = one_free_cell(tile)
    cells = drawn_cells(seed, 8, 8, START_DRAWS)
    assert ((3, 5) not in cells) if not free16 else (cells.index((3, 5)) == START_DRAWS - 1)
    assert free16 or Tile(int(grid.tiles[cells[-1]])) == Tile[tile]
    cfg = rand(LearnConfig.make(6, 4, seed=seed, slippery=True, grid=grid))
    got, want, cycles, stalls, (starts, draws) = check(grid, cfg, lag)
    assert starts[0] == (3, 5) and draws[0] == START_DRAWS
    last = (1, Tile.O) if tile == "O" else (4, Tile.S)
    assert all((r.steps, r.last_tile) == last for r in got.records)
    if lag:
        walls = want.steps if tile == "W" else 0            # the run's last wall cycle is not a stall
        assert stalls == max(walls - 1, 0) and cycles == want.steps + walls + sum(draws) + lag + 3


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_thesis_map(lag):
    """thesis4x4 (O and E cells to draw), slippery, 40 episodes; lagged runs have no stall, so their
    cycles are steps + draws + S + 3."""
    grid = load_map("thesis4x4")
    cfg = rand(LearnConfig.make(40, 20, seed=7, slippery=True, grid=grid, epsilon_decay=0.9))
    got, want, cycles, stalls, (starts, draws) = check(grid, cfg, lag)
    assert max(draws) > 1 and len(set(starts)) > 3
    if lag:
        assert stalls == 0 and cycles == want.steps + sum(draws) + lag + 3


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_walls_map(lag):
    """A random wall map with O cells, 8 actions, R_W != R_T and a nonzero table: draws land on W, O, E."""
    rng = np.random.default_rng(3)
    grid = random_map(5, 6, rng, 0.3, obstacle=Tile.W)
    tiles = grid.tiles.copy()
    tiles[(tiles == Tile.T) & (rng.random(tiles.shape) < 0.15)] = Tile.O
    grid = type(grid)(tiles, grid.start, grid.name)
    cfg = rand(LearnConfig.make(30, 15, n_actions=8, q_bits=12, slippery=True, seed=12, grid=grid, epsilon_decay=0.9))
    cfg = with_rewards(cfg, r_wall=-int(0.4 * 2 ** cfg.q_frac))
    lo, hi = q_range(cfg.q_bits)
    q0 = rng.integers(lo // 2, hi // 2 + 1, size=(grid.n_states, 8))
    _, _, _, _, (_, draws) = check(grid, cfg, lag, q0)
    assert grid.has_walls and max(draws) > 1


@pytest.mark.parametrize("lag", [0, 3])
def test_single_port_form(lag):
    """The single-port form: a write's port cycle can fall on a probe (exact) or on the first draw's
    cycle (lagged: P1's m waits for its row)."""
    grid = load_map("thesis4x4")
    cfg = rand(LearnConfig.make(30, 12, seed=9, slippery=True, grid=grid, epsilon_decay=0.9))
    check(grid, cfg, lag, single_port=True)


def test_the_input_off_is_the_fixed_start():
    """The design with exploring starts, its input ``random_starts`` left 0: the fixed-start run, equal
    to the model's and to the design without the option, cycle for cycle."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(20, 15, seed=5, slippery=True, grid=grid)
    dut = build_pipelined(grid, rand(cfg))
    assert "random_starts" not in pipelined_inputs(grid, cfg, 0)
    out = {}

    async def testbench(ctx):
        records, cycles = await run_pipelined(ctx, dut, grid, cfg, 0)
        out["run"] = records, cycles, await read_back_sync(ctx, dut, grid)

    run_simulation(dut, testbench)
    records, cycles, q = out["run"]
    want = learn_lagged(grid, cfg)
    assert records == want.records and q.tolist() == want.q.tolist()
    assert cycles == learn_pipelined_amaranth(grid, cfg)[1]


# --- random maps -----------------------------------------------------------------------------------

@settings(max_examples=10, deadline=None)
@given(seed=st.integers(1, 2**32 - 1), rows=st.integers(1, 6), cols=st.integers(2, 6), lag=st.sampled_from([0, 3, 5]),
       n_actions=st.sampled_from([4, 8]), slippery=st.booleans(), max_steps=st.integers(1, 10),
       obstacle=st.sampled_from([Tile.O, Tile.W]), density=st.sampled_from([0.0, 0.3, 0.6]),
       single_port=st.booleans())
def test_random_maps(seed, rows, cols, lag, n_actions, slippery, max_steps, obstacle, density, single_port):
    grid = random_map(rows, cols, np.random.default_rng(seed % 1000), density, obstacle=obstacle)
    cfg = rand(LearnConfig.make(10, max_steps, seed=seed, slippery=slippery, n_actions=n_actions, grid=grid,
                                epsilon_decay=0.8))
    check(grid, cfg, lag, single_port=single_port)


# --- Icarus, Verilator, the command line, the board ------------------------------------------------

@pytest.fixture(scope="module")
def thesis_run():
    """thesis4x4 with exploring starts, lag 3: the model's result and the amaranth driver's cycles."""
    grid = load_map("thesis4x4")
    cfg = rand(LearnConfig.make(25, 15, seed=4, slippery=True, grid=grid, epsilon_decay=0.9, lag=3))
    return grid, cfg, (learn_lagged(grid, cfg, lag=3), learn_pipelined_amaranth(grid, cfg, lag=3)[1])


def test_iverilog(thesis_run, tmp_path):
    grid, cfg, want = thesis_run
    got, cycles = learn_pipelined_iverilog(grid, cfg, lag=3, workdir=tmp_path)
    assert_same_run(got, cycles, want)
    assert "random_starts" in input_widths(grid, cfg) and ".random_starts(random_starts)" in (
        tmp_path / "tb_plearner.v").read_text()


def test_verilator(thesis_run, tmp_path):
    """The empty design, the map written through ``env_wr``."""
    grid, cfg, want = thesis_run
    got, cycles = learn_pipelined_verilator(grid, cfg, lag=3, load=True, cache=tmp_path / "cache")
    assert_same_run(got, cycles, want)


@pytest.mark.parametrize("extra", [["--lag", "0"], ["--lag", "5", "--map", "indoor11x11"]])
def test_cli_equals_the_model(extra, capsys):
    """``qaccel learn --learner pipelined --starts random --backend amaranth --json`` equals the same
    command on ``--backend model`` (table, episodes, flag)."""
    argv = ["learn", "--map", "thesis4x4", "--episodes", "15", "--seed", "3", "--slippery", "--json",
            "--starts", "random", *extra]
    assert_cli_equals_model(argv, capsys)


@pytest.mark.parametrize("backend", [BOARD, BOARD_WALLS])
def test_board_refuses_random_starts(backend):
    """The board's bitstreams are built without exploring starts: exit 2 naming ``--starts random``, also
    through the driver's check; the simulators take it."""
    grid = load_map("thesis4x4")
    cfg = rand(LearnConfig.make(3, 10, grid=grid))
    with pytest.raises(UserError, match="--starts random"):
        check_learner("pipelined", grid, cfg, backend)
    with pytest.raises(UserError, match="--starts random"):
        check_board_learner(SimpleNamespace(walls=backend == BOARD_WALLS, pipelined=True), grid, cfg)
    for sim in ("amaranth", "iverilog", "verilator"):
        assert check_learner("pipelined", grid, cfg, sim) == "pipelined"
