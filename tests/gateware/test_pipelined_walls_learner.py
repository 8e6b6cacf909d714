"""Walls in the pipelined learner (gateware/learn/pipelined.py with ``walls=True``, docs/spec.md 9.9 and
11.1) against the fixed-point models: exact mode against sw/learn.py, lagged against sw/lagged.py.

Every run compares the records, the final table, the policy words, the saturation flag, the writes
with the model's updates (in step order), the steps with the model's trace (a blocked move's cell is
the wall's, the target computed here from the map), and the cycles and stalls with
:func:`expected_cycles`: the timing rules of section 9.9 -- a move into a wall has one *wall cycle*
(a stall: no step, P1 held, lagged the whole pipeline held, no end decided), then is a bump --
stepped cycle by cycle from the model's trace. Hand-worked maps check values, counts and records
worked out here; Icarus, Verilator and ``qaccel learn`` run a wall map too.
"""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog
from qaccel.backends.learners import BOARD, BOARD_WALLS, check_learner
from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
from qaccel.cli import main
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, parse_map, random_map
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.tiles import Tile
from sw.lagged import learn_lagged

from pipelined_timing import assert_same_run, check_run


def with_rewards(cfg, **rewards):
    """``cfg`` with the fixed-point rewards given (``r_wall``, ``r_step`` ...) replaced."""
    return LearnConfig(**{**cfg.as_dict(), **rewards})


def fixed(cfg, x):
    return int(round(x * 2 ** cfg.q_frac))


def check(grid, cfg, lag, q_init=None):
    """:func:`pipelined_timing.check_run`: (hw result, model result, cycles, stalls, walls)."""
    return check_run(grid, cfg, lag, q_init)[:5]


# --- hand-worked maps ------------------------------------------------------------------------------

@pytest.mark.parametrize("lag", [0, 3, 5])
def test_first_step_into_the_wall_beside_the_start(lag):
    """A first step right into the wall beside the start (a table of zeros but Q[s][right] = 1):
    s' = s, rho = R_W, m = 1 (the row before its own write), worked out below; the episode (1 step,
    the limit) ends on S, never W."""
    grid = parse_map("SWE\nTTT")
    cfg = LearnConfig.make(1, 1, epsilon_start=0, epsilon_min=0, seed=3, grid=grid)
    cfg = with_rewards(cfg, r_wall=-fixed(cfg, 0.75))
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0, 1] = 1                                           # greedy: right, into the wall
    got, want, cycles, stalls, walls = check(grid, cfg, lag, q0)
    assert walls == 1 and [(r.last_tile, r.steps) for r in got.records] == [(Tile.S, 1)]
    expect = q0.copy()
    # rho = R_W; m = max(Q[s]) read before the write: the entry's own old 1; t = R_W + (gamma_q * 1) >> 16
    expect[0, 1] = 1 + ((cfg.alpha_q * (cfg.r_wall + ((cfg.gamma_q * 1) >> 16) - 1)) >> 16)
    assert got.q.tolist() == expect.tolist()


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_wall_beside_the_start_learned(lag):
    """A wall beside the start and a negative R_W: from a table preferring the wall the agent bumps
    into it until the entry falls below the others; the entry ends negative."""
    grid = parse_map("SWTT\nTWWT\nTTTE")
    cfg = LearnConfig.make(40, 30, epsilon_decay=0.9, seed=17, grid=grid)
    cfg = with_rewards(cfg, r_wall=-fixed(cfg, 0.5))
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0, 1] = fixed(cfg, 0.5)
    _, want, _, _, walls = check(grid, cfg, lag, q0)
    assert walls > 0 and want.q[0, 1] < 0


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_corridor_between_walls(lag):
    grid = parse_map("WWWWWW\nSTTTTE\nWWWWWW")
    _, _, _, _, walls = check(grid, LearnConfig.make(30, 25, epsilon_decay=0.9, seed=11, slippery=True,
                                                     grid=grid), lag)
    assert walls > 0


@pytest.mark.parametrize("n_actions", [4, 8])
@pytest.mark.parametrize("lag", [0, 3, 5])
def test_walled_in_every_move_blocked(lag, n_actions):
    """The start walled in on every side (diagonals too): every move is into a wall, every episode is
    cut by the limit on S. Lagged, the only stalls are the wall cycles (cycles = steps + walls + S + 3);
    exact with S = 3, every step but the run's first waits for the last one's write: its wall cycle,
    then three cycles (P1 .. P3), so 4 stalls a step."""
    grid = parse_map("WWW\nWSW\nWWW\nTTE")
    cfg = LearnConfig.make(6, 5, seed=5, slippery=True, n_actions=n_actions, grid=grid)
    cfg = with_rewards(cfg, r_wall=-fixed(cfg, 0.1))
    got, want, cycles, stalls, walls = check(grid, cfg, lag)
    assert walls == want.steps == 30
    assert all((r.last_tile, r.steps) == (Tile.S, 5) for r in got.records)
    if lag:
        assert cycles == want.steps + walls + lag + 3
    else:
        assert stalls == 4 * (want.steps - 1)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_walls_and_the_grid_edge(lag):
    """Walls at the edge and inside; R_W differs from R_T, so an edge bump (no wall cycle) is told
    from a plain step by its value."""
    grid = parse_map("SWT\nTTW\nWTE")
    cfg = LearnConfig.make(50, 20, epsilon_decay=0.93, seed=23, slippery=True, grid=grid)
    cfg = with_rewards(cfg, r_wall=-fixed(cfg, 0.3), r_step=-fixed(cfg, 0.05))
    check(grid, cfg, lag)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_edge_bumps_get_r_wall_without_walls(lag):
    """A map without walls and R_W != R_T (the walls form with 2-bit codes): every edge bump's reward
    is R_W, and there are no wall cycles (the lagged count is steps + S + 3)."""
    grid = load_map("thesis4x4")
    cfg = with_rewards(LearnConfig.make(40, 30, seed=4, slippery=True), r_wall=-fixed(LearnConfig.make(1, 1), 0.6))
    _, want, cycles, _, walls = check(grid, cfg, lag)
    assert walls == 0 and not np.array_equal(want.q, learn_lagged(grid, LearnConfig.make(40, 30, seed=4,
                                                                                          slippery=True), lag=lag).q)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_diagonal_between_two_walls(lag):
    """8 actions: from S the diagonal down-right to E passes between two walls and is not blocked; the
    up-right diagonal into a wall is. Greedy on a table preferring down-right: every episode is one
    step to E."""
    grid = parse_map("SW\nWE")
    cfg = LearnConfig.make(5, 4, epsilon_start=0, epsilon_min=0, n_actions=8, seed=2, grid=grid)
    q0 = np.zeros((grid.n_states, 8), dtype=np.int64)
    q0[0, 5] = fixed(cfg, 0.25)                           # (+1, +1)
    got, _, _, _, walls = check(grid, cfg, lag, q0)
    assert walls == 0 and [(r.last_tile, r.steps) for r in got.records] == [(Tile.E, 1)] * 5
    grid = parse_map("TW\nSE")                            # from S (1, 0) up-right is the wall at (0, 1)
    q0 = np.zeros((grid.n_states, 8), dtype=np.int64)
    q0[2, 3] = fixed(cfg, 0.25)                           # (-1, +1)
    got, _, _, _, walls = check(grid, LearnConfig.make(3, 4, epsilon_start=0, epsilon_min=0, n_actions=8, seed=2,
                                                       grid=grid), lag, q0)
    assert walls > 0


def test_saturation_on_a_wall_map():
    """A narrow W, alpha = gamma = 1 and a start walled in: every entry becomes R_W + max(row), which
    falls below -2^(W-1) and clamps; the flag is the model's in both modes."""
    grid = parse_map("WWW\nWSW\nWWW\nTTE")
    cfg = LearnConfig.make(20, 10, q_bits=6, q_frac=0, rewards=None, seed=3, grid=grid, alpha=1.0, gamma=1.0)
    cfg = with_rewards(cfg, r_goal=15, r_step=1, r_wall=-20)
    for lag in (0, 3, 5):
        _, want, _, _, _ = check(grid, cfg, lag)
        assert want.saturated


# --- random wall maps ------------------------------------------------------------------------------

@settings(max_examples=12, deadline=None)
@given(seed=st.integers(1, 2**32 - 1), rows=st.integers(1, 6), cols=st.integers(2, 6), lag=st.sampled_from([0, 3, 5]),
       n_actions=st.sampled_from([4, 8]), slippery=st.booleans(), alpha=st.integers(1, 65535),
       gamma=st.integers(0, 65535), max_steps=st.integers(1, 12), q_bits=st.integers(6, 16),
       density=st.sampled_from([0.0, 0.2, 0.4]), r_wall=st.floats(-1.0, 0.5))
def test_random_wall_maps(seed, rows, cols, lag, n_actions, slippery, alpha, gamma, max_steps, q_bits, density,
                          r_wall):
    grid = random_map(rows, cols, np.random.default_rng(seed % 1000), density, obstacle=Tile.W)
    cfg = LearnConfig.make(12, max_steps, seed=seed, slippery=slippery, n_actions=n_actions, q_bits=q_bits,
                           grid=grid, epsilon_decay=0.8)
    lo, hi = q_range(q_bits)
    wall = min(max(fixed(cfg, r_wall), lo), hi)
    cfg = LearnConfig(**{**cfg.as_dict(), "alpha_q": alpha, "gamma_q": gamma, "r_wall": wall})
    if cfg.r_wall == cfg.r_step:                           # R_W != R_T: a blocked move is told apart
        cfg = with_rewards(cfg, r_wall=cfg.r_step - 1 if cfg.r_step > lo else cfg.r_step + 1)
    check(grid, cfg, lag)


# --- Icarus, Verilator, the command line -----------------------------------------------------------

def wall_case():
    """A random 6 x 7 wall map with an O or two, 8 actions, W = 12, a nonzero table, R_W != R_T."""
    rng = np.random.default_rng(5)
    grid = random_map(6, 7, rng, 0.3, obstacle=Tile.W)
    tiles = grid.tiles.copy()
    tiles[(tiles == Tile.T) & (rng.random(tiles.shape) < 0.1)] = Tile.O
    grid = type(grid)(tiles, grid.start, grid.name)
    cfg = LearnConfig.make(60, 40, n_actions=8, q_bits=12, slippery=True, seed=8, grid=grid, epsilon_decay=0.95)
    cfg = with_rewards(cfg, r_wall=-fixed(cfg, 0.4))
    lo, hi = q_range(cfg.q_bits)
    assert grid.has_walls and (grid.tiles == Tile.O).any()
    return grid, cfg, rng.integers(lo // 2, hi // 2 + 1, size=(grid.n_states, 8))


@pytest.fixture(scope="module")
def wall_runs():
    """The model's result and the amaranth driver's cycles of :func:`wall_case`, by lag."""
    grid, cfg, q0 = wall_case()
    return {lag: (learn_lagged(grid, cfg, q0, lag), learn_pipelined_amaranth(grid, cfg, q0, lag=lag)[1])
            for lag in (0, 3)}


@pytest.mark.parametrize("lag", [0, 3])
def test_iverilog_wall_map(lag, wall_runs, tmp_path):
    grid, cfg, q0 = wall_case()
    got, cycles = learn_pipelined_iverilog(grid, cfg, q0, lag=lag, workdir=tmp_path)
    assert_same_run(got, cycles, wall_runs[lag])
    assert "reg [2:0] env_img" in (tmp_path / "tb_plearner.v").read_text()


@pytest.mark.parametrize("lag, load", [(0, False), (3, True)])
def test_verilator_wall_map(lag, load, wall_runs, tmp_path):
    """Inline memories, and the empty walls design with the 3-bit image written through ``env_wr``."""
    grid, cfg, q0 = wall_case()
    got, cycles = learn_pipelined_verilator(grid, cfg, q0, lag=lag, load=load, cache=tmp_path / "cache")
    assert_same_run(got, cycles, wall_runs[lag])


def assert_cli_equals_model(argv, capsys):
    """``qaccel ARGV`` with ``--backend amaranth --learner pipelined`` exits 0 and its JSON's table,
    episodes and flag are those of the same command with ``--backend model``."""
    code, out, err = run_cli(argv + ["--backend", "amaranth", "--learner", "pipelined"], capsys)
    assert code == 0, err
    got = json.loads(out)
    code, out, err = run_cli(argv + ["--backend", "model"], capsys)
    assert code == 0, err
    want = json.loads(out)
    assert got["learner"] == "pipelined" and got["q"] == want["q"] and got["episodes"] == want["episodes"]
    assert got["saturated"] == want["saturated"]


def run_cli(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("extra", [[], ["--lag", "3", "--reward-wall", "-0.5"]])
def test_cli_indoor_map(extra, capsys):
    """``qaccel learn --learner pipelined --backend amaranth --map indoor11x11`` (a built-in map with
    walls): exit 0, the JSON's table and episodes those of the model run of the same command."""
    argv = ["learn", "--map", "indoor11x11", "--episodes", "15", "--seed", "3", "--slippery", "--json", *extra]
    assert_cli_equals_model(argv, capsys)


@pytest.mark.parametrize("lag", [0, 5])
def test_indoor_map_through_learn_on(lag):
    """The same map through :func:`qaccel.runs.learning.learn_on`: amaranth with ``learner="pipelined"``
    equals the model (which dispatches to sw/learn.py or sw/lagged.py)."""
    grid = load_map("indoor11x11")
    cfg = LearnConfig(**{**LearnConfig.make(10, 60, seed=6, slippery=True, grid=grid).as_dict(), "lag": lag})
    got, _ = learn_on("amaranth", grid, cfg, learner="pipelined")
    want, _ = learn_on("model", grid, cfg)
    assert first_learn_difference(got, want) is None, first_learn_difference(got, want)


def test_board_bitstream_still_refuses_walls():
    """A board bitstream of the pipelined learner built without its walls form (``BOARD``): walls and
    --reward-wall are exit 2 there; the walls form (``BOARD_WALLS``) and the simulators take them."""
    assert check_learner("pipelined", load_map("indoor11x11"), LearnConfig.make(3, 10, grid=load_map("indoor11x11")),
                         BOARD_WALLS) == "pipelined"
    grid = load_map("indoor11x11")
    cfg = LearnConfig.make(3, 10, grid=grid)
    with pytest.raises(UserError, match="a map with walls"):
        check_learner("pipelined", grid, cfg, BOARD)
    thesis = load_map("thesis4x4")
    with pytest.raises(UserError, match="--reward-wall"):
        check_learner("pipelined", thesis, with_rewards(LearnConfig.make(3, 10), r_wall=-5), BOARD)
    assert check_learner("pipelined", grid, cfg, "amaranth") == "pipelined"
