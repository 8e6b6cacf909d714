"""The pipelined learner (gateware/learn/pipelined.py) against the fixed-point models: exact mode
against sw/learn.py (docs/spec.md section 9.2), lagged mode against sw/lagged.py (9.8, D = 3).

Every run compares the records, the final table, the policy words, the saturation flag, the
sequence of writes with the model's updates, the steps with the model's trace, and the cycle count
with :func:`expected_cycles`, a cycle-by-cycle reading of the timing rules of section 9.9 written
here from the model's trace. The hazard cases are named tests: a bump on every step, a return to
the cell of two steps before, the step limit of 1, a start next to the goal, a stalling consumer.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, parse_map, random_map
from sw.lagged import learn_lagged

from pipelined_timing import check_run


def check(grid, cfg, lag, q_init=None, ready=None):
    """:func:`pipelined_timing.check_run` (the consumer ``ready``): (hw, model, cycles, stalls)."""
    return check_run(grid, cfg, lag, q_init, ready=ready)[:4]


def fixed(cfg, x):
    return int(round(x * 2 ** cfg.q_frac))


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_bump_on_every_step(lag):
    """From (0,0) of "SO/OE" a table preferring left and up keeps the agent bumping: in exact mode
    every choice waits for the update of the step before (three stalls a step; the start cell is the
    bumping cell, so an episode's first step waits for the last one's update too)."""
    grid = parse_map("SO\nOE")
    cfg = LearnConfig.make(3, 40, epsilon_start=0, epsilon_min=0, seed=5, grid=grid)
    cfg = LearnConfig(**{**cfg.as_dict(), "r_step": -fixed(cfg, 0.25)})
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0] = [fixed(cfg, 1.0), -fixed(cfg, 1.0), fixed(cfg, 1.0), -fixed(cfg, 1.0)]
    _, want, cycles, stalls = check(grid, cfg, lag, q0)
    if lag == 0:
        assert stalls == 3 * (want.steps - 1)   # every step but the run's first waits 3 (all in one row)


def test_lag_changes_the_bumping_run():
    """The lag is not a no-op: on the bumping run above the lagged model learns another table."""
    grid = parse_map("SO\nOE")
    cfg = LearnConfig.make(3, 40, epsilon_start=0, epsilon_min=0, seed=5, grid=grid)
    cfg = LearnConfig(**{**cfg.as_dict(), "r_step": -fixed(cfg, 0.25)})
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0] = [fixed(cfg, 1.0), -fixed(cfg, 1.0), fixed(cfg, 1.0), -fixed(cfg, 1.0)]
    assert not np.array_equal(learn_lagged(grid, cfg, q0, lag=0).q, learn_lagged(grid, cfg, q0, lag=3).q)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_corridor_returns(lag):
    """A corridor with exploration: the agent returns to the cell of two steps before often."""
    grid = parse_map("STTTTE")
    check(grid, LearnConfig.make(30, 20, epsilon_decay=0.9, seed=11, grid=grid), lag)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_start_next_to_goal_and_obstacle(lag):
    for text in ("SE", "ES", "OSE", "S\nE", "SO\nTE"):
        grid = parse_map(text)
        check(grid, LearnConfig.make(25, 7, seed=3, slippery=True, grid=grid), lag)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_step_limit_of_one(lag):
    """Every episode is one step, cut by the limit: its bootstrap row is the landing row, read
    while the next episode's first step comes from the start row register."""
    grid = load_map("thesis4x4")
    _, want, _, _ = check(grid, LearnConfig.make(40, 1, seed=9, slippery=True), lag)
    assert all(r.steps == 1 for r in want.records)


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_stalling_consumer(lag):
    """A consumer that is not always ready changes the cycles, never a result (D counts steps)."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(30, 30, seed=2, slippery=True)
    _, _, fast, _ = check(grid, cfg, lag)
    _, _, slow, _ = check(grid, cfg, lag, ready=lambda cycle: cycle % 40 == 0)
    assert slow > fast


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_thesis_run_and_initial_table(lag):
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(120, 100, seed=1, slippery=True)
    lo, hi = q_range(cfg.q_bits)
    q0 = np.random.default_rng(4).integers(lo // 4, hi // 4, size=(grid.n_states, 4))
    got, want, cycles, _ = check(grid, cfg, lag, q0)
    if lag:
        assert cycles == want.steps + lag + 3


def test_saturation_flag():
    """Rewards near the top of a narrow W clamp: the flag is the model's in both modes."""
    grid = parse_map("STE")
    cfg = LearnConfig.make(20, 10, q_bits=6, q_frac=0, rewards=None, seed=3, grid=grid, alpha=1.0, gamma=1.0)
    cfg = LearnConfig(**{**cfg.as_dict(), "r_goal": 15, "r_step": 15})
    for lag in (0, 3, 5):
        got, want, _, _ = check(grid, cfg, lag)
        assert want.saturated


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(1, 2**32 - 1), side=st.integers(2, 6), lag=st.sampled_from([0, 3, 5]),
       n_actions=st.sampled_from([4, 8]), slippery=st.booleans(), alpha=st.integers(1, 65535),
       gamma=st.integers(0, 65535), max_steps=st.integers(1, 12), q_bits=st.integers(6, 16))
def test_random_runs(seed, side, lag, n_actions, slippery, alpha, gamma, max_steps, q_bits):
    grid = random_map(side, side, np.random.default_rng(seed % 1000), 0.2)
    cfg = LearnConfig.make(12, max_steps, seed=seed, slippery=slippery, n_actions=n_actions, q_bits=q_bits,
                           grid=grid, epsilon_decay=0.8)
    cfg = LearnConfig(**{**cfg.as_dict(), "alpha_q": alpha, "gamma_q": gamma})
    check(grid, cfg, lag)
