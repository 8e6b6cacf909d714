"""SARSA (``--algo sarsa``, docs/spec.md 9.2) in the pipelined learner (gateware/learn/pipelined.py with
``sarsa=True``, section 9.9 "SARSA"; the interlock in gateware/blocks/pipelined_sarsa.py), exact mode,
against the fixed-point model sw/learn.py.

Every amaranth run (:func:`pipelined_timing.check_run`) compares the records, the table, the policy
words, the saturation flag, the writes with the model's updates in the order it applies them (a pending
update at the next step), every step's cell and actions with the model's trace, and the cycles and
stalls with :func:`pipelined_timing.expected_cycles` (its SARSA rules). A hand-worked case -- a bump
after a bump on one entry, then the step limit -- checks the values by the update formula and the cycle
count by hand; Icarus, Verilator and ``qaccel learn`` run SARSA too, and the refusals are exit 2.
"""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelined_timing import assert_same_run, check_run
from test_pipelined_walls_learner import assert_cli_equals_model, fixed, run_cli, with_rewards

from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog
from qaccel.backends.learners import BOARD, BOARD_WALLS, check_learner
from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
from qaccel.board.driver import check_board_learner
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, parse_map, random_map
from qaccel.prng import xorshift32
from qaccel.tiles import Tile
from sw.learn import learn

UP = 2                                   # the 4-action set's code for up (qaccel.actions)


def sarsa(cfg):
    """``cfg`` with ``--algo sarsa``."""
    return replace(cfg, algo="sarsa")


def check(grid, cfg, q_init=None, single_port=False):
    """:func:`pipelined_timing.check_run` of an exact SARSA run: (hw result, model result, cycles, stalls)."""
    assert cfg.algo == "sarsa"
    return check_run(grid, cfg, 0, q_init, single_port)[:4]


def updated(cfg, q, m, rho):
    """Section 9.2's update written out: sat_W(q + ((alpha_q * (rho + ((gamma_q * m) >> 16) - q)) >> 16))."""
    lo, hi = q_range(cfg.q_bits)
    return min(hi, max(lo, q + ((cfg.alpha_q * (rho + ((cfg.gamma_q * m) >> 16) - q)) >> 16)))


# --- hand-worked -----------------------------------------------------------------------------------

@pytest.mark.parametrize("steps", [3, 5])
def test_bump_after_bump_on_one_entry(steps):
    """From a table preferring up at the start (the grid's edge), greedy: every step bumps with up, so
    update k (pending) has m = Q[s][up] read before it and its Q[s][up] includes update k - 1 (the same
    entry, one step before); the last step is cut: m = max of the row, which includes update k - 1.
    Timing by hand (S = 3): step 2 is taken in cycle 2 (its predecessor pending in P1), every later step
    waits S - 1 = 2 cycles for its predecessor's write of the same entry (P1 waits, the step with it),
    then the cut update waits for that write too (its landing row): cycles = 3 * steps + 3."""
    grid = parse_map("STTE")
    cfg = sarsa(LearnConfig.make(1, steps, epsilon_start=0, epsilon_min=0, seed=5, grid=grid))
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0, UP] = fixed(cfg, 0.5)
    got, want, cycles, stalls = check(grid, cfg, q0)
    v = int(q0[0, UP])
    for _ in range(steps):                  # every update: q and m the entry as its predecessor left it
        v = updated(cfg, v, v, cfg.r_wall)
    assert v > 0                            # so up stays the greedy choice throughout
    expect = q0.copy()
    expect[0, UP] = v
    assert got.q.tolist() == expect.tolist()
    assert [(r.last_tile, r.steps) for r in got.records] == [(Tile.S, steps)]
    assert (cycles, stalls) == (3 * steps + 3, 2 * (steps - 2))


def test_pending_update_takes_the_next_choice_not_the_maximum():
    """``STE``, two steps, every choice random (seed 8: the PRNG's first two states, written out here,
    choose right, then up): step 1 moves S -> T and its update is pending; step 2 chooses up at T, whose
    entry is not the row's maximum, and bumps (the step limit). So update 1 takes m = Q[T][up] (not
    max Q[T]) and update 2, cut, m = max Q[T] = Q[T][down]; both worked out by the formula of 9.2."""
    grid = parse_map("STE")
    cfg = sarsa(LearnConfig.make(1, 2, epsilon_start=1.0, epsilon_min=1.0, seed=8, grid=grid))
    cfg = with_rewards(cfg, r_step=-fixed(cfg, 0.125), r_wall=-fixed(cfg, 0.375))
    x1 = xorshift32(8)
    x2 = xorshift32(x1)
    assert [(x >> 16) & 3 for x in (x1, x2)] == [1, UP] and all((x & 0xFFFF) < cfg.eps0 for x in (x1, x2))
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[1] = [fixed(cfg, 0.125), fixed(cfg, 0.25), fixed(cfg, -0.5), fixed(cfg, 0.75)]
    got, _, _, _ = check(grid, cfg, q0)
    expect = q0.copy()
    expect[0, 1] = updated(cfg, 0, int(q0[1, UP]), cfg.r_step)              # m = Q[T][up], the next choice
    expect[1, UP] = updated(cfg, int(q0[1, UP]), int(q0[1].max()), cfg.r_wall)   # cut: m = max Q[T]
    assert got.q.tolist() == expect.tolist()
    assert [(r.last_tile, r.steps) for r in got.records] == [(Tile.T, 2)]


# --- presets and random maps -----------------------------------------------------------------------

def wall_case(n_actions=8):
    """A random 6 x 7 wall map with an O or two, W = 12, a nonzero table, R_W != R_T, slippery."""
    rng = np.random.default_rng(5)
    grid = random_map(6, 7, rng, 0.3, obstacle=Tile.W)
    tiles = grid.tiles.copy()
    tiles[(tiles == Tile.T) & (rng.random(tiles.shape) < 0.1)] = Tile.O
    grid = type(grid)(tiles, grid.start, grid.name)
    cfg = sarsa(LearnConfig.make(40, 30, n_actions=n_actions, q_bits=12, slippery=True, seed=8, grid=grid,
                                 epsilon_decay=0.95))
    cfg = with_rewards(cfg, r_wall=-fixed(cfg, 0.4))
    lo, hi = q_range(cfg.q_bits)
    assert grid.has_walls and (grid.tiles == Tile.O).any()
    return grid, cfg, rng.integers(lo // 2, hi // 2 + 1, size=(grid.n_states, n_actions))


def thesis(**kw):
    """thesis4x4, 60 episodes of at most 30 steps, slippery, SARSA, a step reward of -0.05 (``kw``
    replaces LearnConfig fields) and a random table of small values: ``(grid, cfg, q0)``."""
    grid = load_map("thesis4x4")
    cfg = sarsa(LearnConfig.make(60, 30, slippery=True, seed=2, epsilon_decay=0.93, grid=grid))
    cfg = replace(with_rewards(cfg, r_step=-fixed(cfg, 0.05)), **kw)
    return grid, cfg, np.random.default_rng(3).integers(-200, 200, size=(grid.n_states, cfg.n_actions))


def all_options():
    """:func:`wall_case` with 4 actions, exploring starts and random ties."""
    grid, cfg, q0 = wall_case(4)
    return grid, replace(cfg, starts="random", ties="random"), q0


PRESETS = {
    "thesis": lambda: (*thesis(), False),
    "thesis, 8 actions": lambda: (*thesis(n_actions=8), False),
    "thesis, exploring starts": lambda: (*thesis(starts="random"), False),
    "thesis, random ties": lambda: (*thesis(ties="random", slippery=False), False),
    "thesis, single port": lambda: (*thesis(), True),
    "walls, 8 actions": lambda: (*wall_case(), False),
    "walls, 4 actions, all options, single port": lambda: (*all_options(), True),
    "indoor11x11": lambda: (*indoor(), None, False),
}


def indoor():
    """indoor11x11 (a built-in map with walls), 8 episodes of at most 60 steps, R_W = -0.25: ``(grid, cfg)``."""
    grid = load_map("indoor11x11")
    cfg = sarsa(LearnConfig.make(8, 60, seed=6, slippery=True, grid=grid))
    return grid, with_rewards(cfg, r_wall=-fixed(cfg, 0.25))


@pytest.mark.parametrize("name", PRESETS)
def test_preset_equals_the_model(name):
    """Each preset: the run equals the model (check_run), and SARSA was not ignored: Q-learning's table
    (the model's) differs."""
    grid, cfg, q0, single_port = PRESETS[name]()
    _, want, _, _ = check(grid, cfg, q0, single_port)
    assert want.q.tolist() != learn(grid, replace(cfg, algo="q"), q0).q.tolist()


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(1, 2**32 - 1), rows=st.integers(1, 6), cols=st.integers(2, 6),
       n_actions=st.sampled_from([4, 8]), slippery=st.booleans(), max_steps=st.integers(1, 12),
       obstacle=st.sampled_from([Tile.O, Tile.W]), density=st.sampled_from([0.0, 0.3, 0.6]),
       starts=st.sampled_from(["fixed", "random"]), ties=st.sampled_from(["lowest", "random"]),
       single_port=st.booleans(), table=st.booleans())
def test_random_maps(seed, rows, cols, n_actions, slippery, max_steps, obstacle, density, starts, ties, single_port,
                     table):
    grid = random_map(rows, cols, np.random.default_rng(seed % 1000), density, obstacle=obstacle)
    cfg = sarsa(LearnConfig.make(10, max_steps, seed=seed, slippery=slippery, n_actions=n_actions, grid=grid,
                                 epsilon_decay=0.8, q_bits=10, starts=starts, ties=ties))
    lo, hi = q_range(cfg.q_bits)
    q0 = np.random.default_rng(seed).integers(lo // 4, hi // 4, size=(grid.n_states, n_actions)) if table else None
    check(grid, cfg, q0, single_port)


# --- Icarus, Verilator, the command line, the refusals ---------------------------------------------

@pytest.fixture(scope="module")
def wall_run():
    """:func:`wall_case` with exploring starts and random ties: the model's result and the amaranth cycles."""
    grid, cfg, q0 = wall_case()
    cfg = replace(cfg, starts="random", ties="random")
    return grid, cfg, q0, (learn(grid, cfg, q0), learn_pipelined_amaranth(grid, cfg, q0)[1])


def test_iverilog(wall_run, tmp_path):
    grid, cfg, q0, want = wall_run
    got, cycles = learn_pipelined_iverilog(grid, cfg, q0, workdir=tmp_path)
    assert_same_run(got, cycles, want)


@pytest.mark.parametrize("load", [False, True])
def test_verilator(load, wall_run, tmp_path):
    """Inline memories, and the empty SARSA design (its own cached build) with the images written in."""
    grid, cfg, q0, want = wall_run
    got, cycles = learn_pipelined_verilator(grid, cfg, q0, load=load, cache=tmp_path / "cache")
    assert_same_run(got, cycles, want)


@pytest.mark.parametrize("extra", [["--map", "thesis4x4", "--episodes", "20"],
                                   ["--map", "indoor11x11", "--episodes", "8", "--max-steps", "60", "--starts", "random",
                                    "--ties", "random", "--reward-wall", "-0.25"]])
def test_cli_equals_the_model(extra, capsys):
    """``qaccel learn --learner pipelined --algo sarsa --backend amaranth --json`` equals the same command
    on ``--backend model`` (table, episodes, flag)."""
    argv = ["learn", "--seed", "3", "--slippery", "--json", "--algo", "sarsa", *extra]
    assert_cli_equals_model(argv, capsys)


@pytest.mark.parametrize("backend", ["amaranth", "iverilog", "verilator"])
@pytest.mark.parametrize("lag", ["3", "5"])
def test_cli_refuses_a_lag(backend, lag, capsys):
    """SARSA with a lag (a pipelined design's depth) is exit 2 naming --lag (the run's settings refuse it)."""
    code, _, err = run_cli(["learn", "--map", "thesis4x4", "--episodes", "2", "--algo", "sarsa", "--learner",
                            "pipelined", "--backend", backend, "--lag", lag], capsys)
    assert code == 2 and f"--lag {lag}: expected 0 with --algo sarsa" in err and "Traceback" not in err


@pytest.mark.parametrize("backend", [BOARD, BOARD_WALLS])
def test_board_refuses_sarsa(backend):
    """The board's bitstreams are built without SARSA: exit 2 naming ``--algo sarsa``, also through the
    driver's check; the simulators take it, Q-learning stays allowed on the board."""
    grid = load_map("thesis4x4")
    cfg = sarsa(LearnConfig.make(3, 10, grid=grid))
    with pytest.raises(UserError, match="--algo sarsa"):
        check_learner("pipelined", grid, cfg, backend)
    with pytest.raises(UserError, match="--algo sarsa"):
        check_board_learner(SimpleNamespace(walls=backend == BOARD_WALLS, pipelined=True), grid, cfg)
    for sim in ("amaranth", "iverilog", "verilator"):
        assert check_learner("pipelined", grid, cfg, sim) == "pipelined"
    assert check_learner("pipelined", grid, replace(cfg, algo="q"), backend) == "pipelined"
