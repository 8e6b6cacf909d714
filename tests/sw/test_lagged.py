"""The lagged learning model (docs/spec.md section 9.8) on hand-worked cases and against an
independent reading of its rule."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from qaccel.learnconfig import LearnConfig, update_value
from qaccel.maps import load_map, parse_map, random_map
from qaccel.tiles import Tile
from sw.lagged import learn_lagged
from sw.learn import learn


def test_lag_zero_is_section_9():
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(300, 50, slippery=True)
    a, b = learn(grid, cfg), learn_lagged(grid, cfg, lag=0)
    assert a.records == b.records and np.array_equal(a.q, b.q)


def test_lag_one_reads_the_row_before_the_last_update_by_hand():
    # "STE", warehouse rewards (F = 7, R_T = -128), greedy from a zero table, 3 steps.
    # Step 0: left from A1, a bump; v0 = floor(6554 * -128 / 65536) = -13 into Q[0][0].
    # D = 0: step 1 sees Q[0] = [-13, 0, 0, 0] -> right to A2 (v1 = -13 into Q[0][1]);
    #        step 2 at A2, zero row -> left back to A1 (m = max Q[0] = 0: v2 = -13 into Q[1][0]).
    # D = 1: step 1 reads its row from T(-1), all zero -> left again, a bump (v1 = -13 into Q[0][0]);
    #        step 2 reads T(0): Q[0] = [-13, 0, 0, 0] -> right to A2 (v2 = -13 into Q[0][1]).
    grid = parse_map("STE")
    cfg = LearnConfig.make(1, 3, rewards="warehouse", epsilon_start=0, epsilon_min=0)
    assert (cfg.q_frac, cfg.r_step) == (7, -128)
    for lag, cells, q0, q1 in ((0, [(0, 0), (0, 1), (0, 0)], [-13, -13, 0, 0], [-13, 0, 0, 0]),
                               (1, [(0, 0), (0, 0), (0, 1)], [-13, -13, 0, 0], [0, 0, 0, 0])):
        trace = []
        res = learn_lagged(grid, cfg, lag=lag, trace=trace)
        assert [(t.a, t.b) for t in trace] == cells
        assert res.q[0].tolist() == q0 and res.q[1].tolist() == q1


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), prng=st.integers(1, 2 ** 32 - 1), slippery=st.booleans(),
       starts=st.sampled_from(["fixed", "random"]))
def test_a_lag_beyond_the_run_reads_only_the_initial_table(seed, prng, slippery, starts):
    # With D larger than the run every read is of T(-1), the initial table: each step's value is
    # computed from q_init alone, and the final entry is the last step's value for it.
    rng = np.random.default_rng(seed)
    grid = random_map(5, 5, rng, 0.2, obstacle=Tile.W)
    cfg = LearnConfig.make(8, 12, rewards="warehouse", seed=prng, slippery=slippery, starts=starts,
                           epsilon_decay=0.8)
    q_init = rng.integers(-300, 300, size=(grid.n_states, 4))
    trace = []
    res = learn_lagged(grid, cfg, q_init=q_init, lag=10 ** 6, trace=trace)
    want = q_init.copy()
    for t in trace:
        (state, c, v), = t.updates  # state: where the step began
        blocked = state == grid.state(t.a, t.b)  # every action moves, so only a blocked move stays
        rho = (cfg.r_wall if blocked else cfg.r_goal if t.tile == Tile.E else
               cfg.r_obstacle if t.tile == Tile.O else cfg.r_step)
        m = 0 if t.tile in (Tile.O, Tile.E) else int(q_init[grid.state(t.a, t.b)].max())
        assert v == update_value(int(q_init[state, c]), rho, m, cfg)[0]
        want[state, c] = v
    assert np.array_equal(res.q, want)


def test_sarsa_with_a_lag_is_refused():
    with pytest.raises(ValueError, match="Q-learning"):
        learn_lagged(load_map("thesis4x4"), LearnConfig.make(1, 5, algo="sarsa"), lag=1)
