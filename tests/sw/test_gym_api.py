"""sw.env.GridWorld as a Gymnasium environment: the API checker, registration, seeding, P against step(),
rendering."""

import importlib
import math
import subprocess
import sys
import warnings
from collections import Counter, defaultdict

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import qaccel
from qaccel.errors import FieldError
from qaccel.maps import load_map, parse_map
from qaccel.rewards import WAREHOUSE
from sw.env import GridWorld

ENV_ID = "qaccel/GridWorld-v0"


@pytest.fixture(autouse=True)
def warnings_are_errors():
    """Gymnasium's checker reports most problems as warnings: fail on any."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("kwargs", [
    {}, {"slippery": True}, {"n_actions": 8, "slippery": True}, {"render_mode": "ansi"},
    {"render_mode": "rgb_array", "rewards": WAREHOUSE},
])
def test_check_env_on_the_class(kwargs):
    # without a spec the checker cannot make the other render modes, and says so; the rest must be silent
    warnings.filterwarnings("ignore", message=".*not having a spec")
    check_env(GridWorld(load_map("thesis4x4"), **kwargs))


@pytest.mark.parametrize("map_name", ["thesis4x4", "warehouse8x8"])
def test_check_env_on_make(map_name):
    env = gym.make(ENV_ID, map=map_name, slippery=True)
    check_env(env.unwrapped)  # with a spec: also makes and checks every render mode
    env.close()


def test_make_passes_map_and_slippery():
    env = gym.make(ENV_ID, map="frozenlake8x8", slippery=True, n_actions=8, rewards="warehouse", max_steps=7)
    inner = env.unwrapped
    assert isinstance(inner, GridWorld)
    assert inner.grid == load_map("frozenlake8x8") and inner.slippery and inner.n_actions == 8
    assert inner.rewards == WAREHOUSE and inner.max_steps == 7
    assert env.observation_space == gym.spaces.Discrete(64) and env.action_space == gym.spaces.Discrete(8)
    assert env.spec.max_episode_steps is None  # no TimeLimit: the environment's own limit is the only one
    env.reset(seed=0)
    flags = [env.step(0)[2:4] for _ in range(7)]  # left from the start bumps: truncated at step 7
    assert flags == [(False, False)] * 6 + [(False, True)]


def test_make_defaults_to_thesis4x4_deterministic():
    env = gym.make(ENV_ID)
    assert env.unwrapped.grid == load_map("thesis4x4") and not env.unwrapped.slippery
    assert env.unwrapped.max_steps == 100


def test_make_with_a_map_file_and_a_gridmap(tmp_path):
    path = tmp_path / "tiny.txt"
    path.write_text("STE\nOTT\n")
    assert gym.make(ENV_ID, map=str(path)).unwrapped.grid == parse_map("STE\nOTT")
    assert gym.make(ENV_ID, grid=parse_map("SE")).unwrapped.n_states == 2


def test_constructor_refusals():
    with pytest.raises(ValueError, match="not both"):
        GridWorld(load_map("thesis4x4"), map="thesis4x4")
    with pytest.raises(ValueError, match="render_mode"):
        GridWorld(render_mode="human")
    with pytest.raises(FieldError, match="rewards"):
        GridWorld(rewards="generous")


def test_registration_survives_a_reimport():
    spec = gym.spec(ENV_ID)
    importlib.reload(qaccel)  # warnings are errors: "Overriding environment" would fail here
    assert gym.spec(ENV_ID) == spec
    assert spec.entry_point == "sw.env:GridWorld"


def test_importing_qaccel_does_not_import_sw():
    code = ("import sys, gymnasium, qaccel; assert qaccel.GYM_ENV_ID in gymnasium.registry; "
            "assert not any(m == 'sw' or m.startswith('sw.') for m in sys.modules), sorted(sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_seeded_resets_reproduce_rollouts():
    env = gym.make(ENV_ID, map="frozenlake8x8", slippery=True)

    def rollout(seed):
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            out.append((obs, reward, terminated, truncated, info["action"]))
            if terminated or truncated:
                obs, _ = env.reset()
                out.append(obs)
        return out

    assert rollout(11) == rollout(11)
    assert rollout(11) != rollout(12)
    # the same seed in another instance, and the constructor's seed, give the same slips
    other = GridWorld(load_map("frozenlake8x8"), slippery=True, seed=11)
    env.reset(seed=11)
    assert [env.step(3)[4]["action"] for _ in range(30)] == [other.step(3)[4]["action"] for _ in range(30)]


def test_reset_seeds_gymnasiums_generator():
    env = GridWorld(load_map("thesis4x4"), slippery=True)
    env.reset(seed=42)
    assert env.np_random_seed == 42
    assert env.np_random.bit_generator.state == np.random.default_rng(42).bit_generator.state


@pytest.mark.parametrize("n_actions", [4, 8])
def test_P_matches_step_statistics(n_actions):
    env = GridWorld(load_map("thesis4x4"), n_actions=n_actions, slippery=True, seed=1)
    n = 400
    for s in range(env.n_states):
        for a in range(n_actions):
            want = defaultdict(float)
            for prob, s2, reward, terminated in env.P[s][a]:
                want[(s2, reward, terminated)] += prob
            got = Counter()
            for _ in range(n):
                env.reset()
                env.s = s  # put the agent in s (the start is fixed; this is a white-box test)
                s2, reward, terminated, truncated, info = env.step(a)
                got[(s2, reward, terminated)] += 1
                assert info["prob"] == pytest.approx(1 / len(env.P[s][a]))
            assert set(got) <= set(want), (s, a, got, want)
            for key, p in want.items():
                se = math.sqrt(p * (1 - p) / n)
                assert abs(got[key] / n - p) <= 4 * se + 1e-12, (s, a, key, got[key] / n, p)


def test_render_ansi():
    env = GridWorld(load_map("thesis4x4"), render_mode="ansi")
    env.reset()
    text = env.render()
    assert isinstance(text, str)
    assert text.splitlines() == ["[S] T  T  T ", " T  O  T  O ", " T  T  T  O ", " O  T  T  E "]
    env.step(3)  # down
    lines = env.render().splitlines()
    assert lines[0] == "  (down)" and lines[2] == "[T] O  T  O "


@pytest.mark.parametrize("map_name", ["thesis4x4", "frozenlake8x8", "warehouse8x8"])
def test_render_rgb_array(map_name):
    grid = load_map(map_name)
    cell = 64  # 64 pixels a cell up to 8x8, then smaller so that a side stays <= 512
    env = GridWorld(grid, render_mode="rgb_array")
    env.reset()
    img = env.render()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8
    assert img.shape == (grid.rows * cell, grid.cols * cell, 3)
    a, b = grid.start
    centre = img[a * cell + cell // 2, b * cell + cell // 2]
    assert centre.tolist() == [0xd6, 0x27, 0x28]  # the agent
    ga, gb = map(int, np.argwhere(grid.tiles == 3)[0])  # a goal tile, away from the agent: green
    assert img[ga * cell + cell // 2, gb * cell + cell // 2].tolist() == [0x74, 0xc4, 0x76]


def test_render_rgb_array_large_map_stays_small():
    grid = parse_map("\n".join(["S" + "T" * 31] + ["T" * 32] * 30 + ["T" * 31 + "E"]))
    img = GridWorld(grid, render_mode="rgb_array").render()
    assert img.shape == (512, 512, 3)


def test_render_without_mode_warns():
    env = GridWorld(load_map("thesis4x4"))
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


# --- walls and reset options (docs/spec.md sections 11.1, 11.7) ------------------------------------------

WALL_MAP = "STWT\nTWTT\nTTOE"  # free: (0,0) (0,1) (0,3) (1,0) (1,2) (1,3) (2,0) (2,1)


def test_check_env_on_a_wall_map():
    warnings.filterwarnings("ignore", message=".*not having a spec")
    check_env(GridWorld(parse_map(WALL_MAP), n_actions=8, slippery=True, render_mode="rgb_array"))


def test_render_rgb_array_colours_walls():
    env = GridWorld(parse_map(WALL_MAP), render_mode="rgb_array")
    env.reset()
    img = env.render()
    assert img[0 * 64 + 32, 2 * 64 + 32].tolist() == [0x25, 0x25, 0x25]  # the wall at (0, 2)


def test_reset_start_option_puts_the_agent_there():
    env = GridWorld(parse_map(WALL_MAP))
    assert env.reset(options={"start": (1, 2)})[0] == 6
    assert env.step(1)[:3] == (7, 0.0, False)  # right from (1, 2) to (1, 3)
    assert env.reset(options={"start": [2, np.int64(1)]})[0] == 9  # a list, numpy integers
    assert env.reset()[0] == 0  # without options: the map's start again
    assert env.reset(options={"starts": "fixed"})[0] == 0 and env.reset(options={})[0] == 0


@pytest.mark.parametrize("options, needle", [
    ({"start": (0, 2)}, "on a wall"), ({"start": (2, 2)}, "on an obstacle"), ({"start": (2, 3)}, "on the goal"),
    ({"start": (3, 0)}, "outside the 3x4 grid"), ({"start": (0, -1)}, "outside"), ({"start": "A1"}, "two integers"),
    ({"start": (0, 1, 2)}, "two integers"), ({"start": (0.0, 1)}, "two integers"), ({"starts": "sometimes"}, "starts"),
    ({"start": (0, 1), "starts": "random"}, "together"), ({"goal": (0, 1)}, "unknown key 'goal'"),
    ("random", "a dict"),
])
def test_reset_refuses_bad_options(options, needle):
    env = GridWorld(parse_map(WALL_MAP))
    with pytest.raises(ValueError, match=needle):
        env.reset(options=options)


def test_random_starts_are_free_cells_each_one_as_often():
    grid = parse_map(WALL_MAP)
    env = GridWorld(grid, seed=3)
    n = 8000
    counts = Counter(env.reset(options={"starts": "random"})[0] for _ in range(n))
    free = [grid.state(a, b) for a, b in grid.free_cells()]
    assert sorted(counts) == free == [0, 1, 3, 4, 6, 7, 8, 9]
    se = math.sqrt(n * (1 / 8) * (7 / 8))
    assert all(abs(c - n / 8) < 5 * se for c in counts.values()), counts
    # drawn from the environment's generator: the same seed, the same starts
    env.reset(seed=21)
    first = [env.reset(options={"starts": "random"})[0] for _ in range(30)]
    env.reset(seed=21)
    assert [env.reset(options={"starts": "random"})[0] for _ in range(30)] == first
    assert len(set(first)) > 1
