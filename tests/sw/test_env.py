"""sw/env.py against Gymnasium's FrozenLake-v1 and hand-worked cases; the docs/spec.md section 7 slip of the
reference model (sw/model.py) against Gymnasium's slippery statistics."""

import dataclasses
import math
from collections import defaultdict

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.toy_text.frozen_lake import MAPS

from qaccel.actions import GYM_TO_OURS
from qaccel.maps import load_map, parse_map
from conftest import exact_success
from qaccel.qtable import from_gymnasium
from sw.gym_ref import gymnasium_success
from qaccel.thesis import FIG_3_9_GYM
from sw.env import INDOOR, PRESETS, THESIS, WAREHOUSE, GridWorld, Rewards, default_max_steps
from sw.model import run

L, R, U, D = 0, 1, 2, 3  # 4-action codes (docs/spec.md section 3)
UL, UR, DR, DL, UP8, DOWN8, LEFT8, RIGHT8 = 1, 3, 5, 7, 2, 6, 0, 4  # 8-action codes


def distribution(outcomes):
    """{(next_state, reward, terminated): total probability} of a P[s][a] list."""
    dist = defaultdict(float)
    for prob, s2, reward, terminated in outcomes:
        dist[(int(s2), float(reward), bool(terminated))] += prob
    return dict(dist)


def assert_same_P(ours, theirs, n_states):
    for s in range(n_states):
        for c in range(4):
            mine = distribution(ours[s][c])
            gyms = distribution(theirs[s][GYM_TO_OURS[c]])
            assert mine.keys() == gyms.keys(), (s, c, mine, gyms)
            for k in mine:
                assert mine[k] == pytest.approx(gyms[k], abs=1e-12), (s, c, k)


@pytest.mark.parametrize("map_name", ["4x4", "8x8"])
@pytest.mark.parametrize("slippery", [False, True])
def test_P_equals_gymnasium_frozenlake(map_name, slippery):
    grid = parse_map("\n".join(MAPS[map_name]), map_name)
    ours = GridWorld(grid, slippery=slippery)
    theirs = gym.make("FrozenLake-v1", map_name=map_name, is_slippery=slippery).unwrapped.P
    assert_same_P(ours.P, theirs, grid.n_states)


def test_builtin_maps_are_gymnasiums():
    assert load_map("thesis4x4") == parse_map("\n".join(MAPS["4x4"]))
    assert load_map("frozenlake8x8") == parse_map("\n".join(MAPS["8x8"]))


def test_P_format_is_gymnasiums():
    env = GridWorld(load_map("thesis4x4"), slippery=True)
    assert env.P[5][L] == [(1.0, 5, 0, True)]  # a hole: Gymnasium's terminal entry
    assert env.P[15][R] == [(1.0, 15, 0, True)]  # the goal
    assert len(env.P[0][R]) == 3 and all(p == pytest.approx(1 / 3) for p, *_ in env.P[0][R])
    det = GridWorld(load_map("thesis4x4"))
    assert det.P[14][R] == [(1.0, 15, 1.0, True)]
    assert det.P[0][L] == [(1.0, 0, 0.0, False)]  # bump


@pytest.mark.parametrize("preset", ["warehouse", "indoor", "thesis"])
@pytest.mark.parametrize("slippery", [False, True])
def test_reward_presets_equal_gymnasium_reward_schedule(preset, slippery):
    # Gymnasium has no reward for a bump (it pays the frozen tile's): compare with wall = step
    rewards = dataclasses.replace(PRESETS[preset], wall=PRESETS[preset].step)
    grid = load_map("frozenlake8x8")
    ours = GridWorld(grid, slippery=slippery, rewards=rewards)
    # Gymnasium's reward_schedule is (goal, hole, frozen).
    theirs = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=slippery,
                      reward_schedule=(rewards.goal, rewards.obstacle, rewards.step)).unwrapped.P
    assert_same_P(ours.P, theirs, grid.n_states)


def test_reward_presets_values():
    assert (THESIS.step, THESIS.obstacle, THESIS.goal) == (0, 0, 1)
    assert (WAREHOUSE.step, WAREHOUSE.obstacle, WAREHOUSE.goal) == (-1, -20, 100)
    assert (INDOOR.step, INDOOR.obstacle, INDOOR.goal) == (-1, -5, 1000)
    env = GridWorld(parse_map("SOE\nTTT"), rewards=Rewards(step=-2, obstacle=-7, goal=9))
    # states: 0 S, 1 O, 2 E / 3 T, 4 T, 5 T
    assert env.P[0][R] == [(1.0, 1, -7.0, True)]
    assert env.P[0][D] == [(1.0, 3, -2.0, False)]
    assert env.P[0][L] == [(1.0, 0, -2.0, False)]  # a bump costs a step
    assert env.P[5][U] == [(1.0, 2, 9.0, True)]
    assert env.reward[5, U] == 9.0 and env.next_state[5, U] == 2 and env.terminal.tolist() == [
        False, True, True, False, False, False]


def test_a_bump_pays_the_wall_reward():
    # docs/spec.md 11.1: a bump at the edge is a blocked move, reward R_W (indoor: -5; default: the step's)
    env = GridWorld(parse_map("STE"), rewards=INDOOR)
    assert env.P[0][L] == [(1.0, 0, -5.0, False)] and env.P[0][R] == [(1.0, 1, -1.0, False)]
    assert GridWorld(parse_map("STE"), rewards=WAREHOUSE).P[0][U] == [(1.0, 0, -1.0, False)]
    assert GridWorld(parse_map("STE"), rewards=Rewards(step=-2, wall=-7)).P[1][D] == [(1.0, 1, -7.0, False)]


def test_eight_actions_diagonal_bump_at_corners():
    grid = parse_map("STT\nTTT\nTTE")
    env = GridWorld(grid, n_actions=8)
    nxt = {c: env.P[0][c][0][1] for c in range(8)}  # from the top-left corner (0, 0)
    assert nxt == {LEFT8: 0, UL: 0, UP8: 0, UR: 0, RIGHT8: 1, DR: 4, DOWN8: 3, DL: 0}
    # top-right corner (0, 2): up-left and down-right leave the grid as a whole -> no sliding
    assert {c: env.P[2][c][0][1] for c in range(8)} == {
        LEFT8: 1, UL: 2, UP8: 2, UR: 2, RIGHT8: 2, DR: 2, DOWN8: 5, DL: 4}
    # bottom-left corner (2, 0)
    assert {c: env.P[6][c][0][1] for c in range(8)} == {
        LEFT8: 6, UL: 6, UP8: 3, UR: 4, RIGHT8: 7, DR: 6, DOWN8: 6, DL: 6}
    # E at (2, 2) is terminal; reached diagonally from (1, 1)
    assert env.P[4][DR] == [(1.0, 8, 1.0, True)]


def test_eight_actions_slip_to_adjacent_codes():
    env = GridWorld(parse_map("TTT\nTST\nTTE"), n_actions=8, slippery=True)
    # from the centre (1, 1), up slips to up-left or up-right
    assert sorted(s2 for _, s2, _, _ in env.P[4][UP8]) == [0, 1, 2]
    # left (code 0) slips to down-left (7) and up-left (1)
    assert sorted(s2 for _, s2, _, _ in env.P[4][LEFT8]) == [0, 3, 6]
    # at the corner (0, 0) up and both its neighbours bump: three entries, all in place
    assert [(round(p, 6), s2) for p, s2, _, _ in env.P[0][UP8]] == [(0.333333, 0)] * 3


def test_step_follows_P_deterministic():
    env = GridWorld(load_map("thesis4x4"))
    obs, info = env.reset(seed=3)
    assert obs == 0
    path = []
    for a in (R, R, D, D, D, R):
        obs, reward, terminated, truncated, info = env.step(a)
        path.append((obs, reward, terminated, truncated))
    assert path == [(1, 0, False, False), (2, 0, False, False), (6, 0, False, False),
                    (10, 0, False, False), (14, 0, False, False), (15, 1, True, False)]


def test_step_limit_truncates():
    env = GridWorld(load_map("thesis4x4"), max_steps=3)
    env.reset()
    assert [env.step(L)[2:4] for _ in range(3)] == [(False, False), (False, False), (False, True)]
    env.reset()  # the count starts again
    assert env.step(L)[2:4] == (False, False)
    # with a limit of 2, landing on the hole (1, 1) at step 2 terminates and does not truncate
    env = GridWorld(load_map("thesis4x4"), max_steps=2)
    env.reset()
    assert env.step(D)[:4] == (4, 0, False, False)
    assert env.step(R)[:4] == (5, 0, True, False)


def test_default_step_limits_are_frozenlakes():
    assert GridWorld(load_map("thesis4x4")).max_steps == 100
    assert GridWorld(load_map("frozenlake8x8")).max_steps == 200
    assert default_max_steps(parse_map("S" + "T" * 9 + "\n" + "T" * 9 + "E")) == 200  # 20 states
    assert default_max_steps(parse_map("\n".join(["S" + "T" * 8] + ["T" * 9] * 7 + ["T" * 8 + "E"]))) == 324


def test_slippery_step_frequencies():
    env = GridWorld(load_map("thesis4x4"), slippery=True, seed=5)
    counts = defaultdict(int)
    n = 3000
    for _ in range(n):
        env.reset()
        counts[env.step(R)[0]] += 1
    # right from (0, 0): right -> 1, its ccw neighbour up -> bump (0), its cw neighbour down -> 4
    assert set(counts) == {0, 1, 4}
    se = math.sqrt((1 / 3) * (2 / 3) / n)
    for s2 in (0, 1, 4):
        assert abs(counts[s2] / n - 1 / 3) < 4 * se


def test_reset_seed_reproducible():
    env = GridWorld(load_map("thesis4x4"), slippery=True)

    def rollout(seed):
        env.reset(seed=seed)
        return [env.step(D)[0] for _ in range(20)]

    assert rollout(11) == rollout(11)
    assert rollout(11) != rollout(12)


# --- the reference model's slip (docs/spec.md section 7) against Gymnasium ---------------------------------

def test_model_slip_matches_gymnasium_success_rate():
    gym_policy = np.argmax(FIG_3_9_GYM, axis=1)  # greedy, Gymnasium action order
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)  # 100-step TimeLimit
    p_exact = exact_success(env.unwrapped.P, gym_policy, 0, 100)
    assert 0.70 < p_exact < 0.78  # DESIGN.md: about 74%

    n_gym = 1500
    p_gym = gymnasium_success(from_gymnasium(FIG_3_9_GYM), n_gym, seed=2024)

    n_model = 6000
    records = run(load_map("thesis4x4"), from_gymnasium(FIG_3_9_GYM), n_model, 100, slippery=True, seed=99)
    p_model = sum(rec.reward for rec in records) / n_model

    se_model = math.sqrt(p_exact * (1 - p_exact) / n_model)
    se_diff = math.sqrt(p_exact * (1 - p_exact) * (1 / n_gym + 1 / n_model))
    assert abs(p_model - p_exact) < 4 * se_model, (p_model, p_exact)
    assert abs(p_model - p_gym) < 4 * se_diff, (p_model, p_gym)


# --- walls (docs/spec.md section 11.1) ----------------------------------------------------------------

def test_a_wall_blocks_a_move_by_hand():
    # states: 0 S, 1 T, 2 W / 3 T, 4 W, 5 E / 6 T, 7 T, 8 T
    env = GridWorld(parse_map("STW\nTWE\nTTT"), rewards=Rewards(step=-1, goal=10, wall=-3), max_steps=5)
    assert env.P[1][R] == [(1.0, 1, -3.0, False)]  # into the wall at (0, 2): stays, the wall's reward
    assert env.P[1][D] == [(1.0, 1, -3.0, False)]  # into the wall at (1, 1)
    assert env.P[0][D] == [(1.0, 3, -1.0, False)] and env.P[8][U] == [(1.0, 5, 10.0, True)]
    env.reset()
    # right to (0, 1), then three blocked moves: the steps count, the episode goes on, truncated at 5
    assert [env.step(a)[:4] for a in (R, R, D, U, L)] == [
        (1, -1.0, False, False), (1, -3.0, False, False), (1, -3.0, False, False),
        (1, -3.0, False, False), (0, -1.0, False, True)]


def test_a_slip_into_a_wall_is_blocked():
    env = GridWorld(parse_map("SWT\nTTE"), slippery=True, rewards=Rewards(step=-1, wall=-4))
    # down from (0, 0): down -> (1, 0); its neighbours left (the edge) and right (the wall) are blocked
    assert distribution(env.P[0][D]) == {(3, -1.0, False): pytest.approx(1 / 3), (0, -4.0, False): pytest.approx(2 / 3)}


def test_wall_map_renders_walls():
    env = GridWorld(parse_map("SW\nTE"), render_mode="ansi")
    env.reset()
    assert env.render().splitlines() == ["[S] W ", " T  E "]
