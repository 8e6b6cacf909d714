"""sw/train.py with walls (docs/spec.md 11.1) and exploring starts (11.2): the trainer's step table
against the reference model's move for every cell and action, hand-worked values of a blocked move,
the draw of random starts, learned shortest paths, large maps, and the runs without either unchanged."""

import math

import numpy as np
import pytest

from qaccel.actions import action_set
from qaccel.errors import FieldError
from qaccel.maps import load_map, parse_map, random_map, shortest_lengths
from qaccel.rewards import INDOOR, WAREHOUSE, Rewards
from qaccel.tiles import FREE, Tile
from sw.env import GridWorld
from sw.model import move
from sw.train import TrainConfig, train

WALLS = ("SWT\nWTE", "STTW\nTWTT\nTWWT\nTTTE", "WWW\nWSW\nWEW", "STTTT\nWWWWT\nETTTT")


def wall_maps():
    """Hand-drawn wall maps and random ones (walls at 30 %), as GridMaps."""
    grids = [parse_map(text) for text in WALLS]
    rng = np.random.default_rng(11)
    grids += [random_map(r, c, rng, obstacle_density=0.3, obstacle=Tile.W) for r, c in ((7, 9), (12, 5))]
    grids.append(load_map("indoor11x11"))
    return grids


@pytest.mark.parametrize("n_actions", [4, 8])
@pytest.mark.parametrize("grid", wall_maps(), ids=lambda g: g.name)
def test_step_table_is_the_models_move_for_every_cell_and_action(grid, n_actions):
    rewards = Rewards(step=-1, obstacle=-3, goal=7, wall=-2)
    env = GridWorld(grid, n_actions=n_actions, rewards=rewards)
    acts = action_set(n_actions)
    for a in range(grid.rows):
        for b in range(grid.cols):
            s = grid.state(a, b)
            for e in range(n_actions):
                if env.terminal[s]:  # O, E: the episode is over, nothing moves
                    assert (env.next_state[s, e], env.reward[s, e]) == (s, 0.0)
                    continue
                na, nb = move(grid, acts, a, b, e)
                blocked = (na, nb) == (a, b)
                assert env.next_state[s, e] == grid.state(na, nb), (a, b, e)
                assert env.reward[s, e] == rewards.of_move(int(grid.tiles[na, nb]), blocked), (a, b, e)


def test_a_diagonal_between_two_walls_is_open():
    env = GridWorld(parse_map("SWT\nWTE"), n_actions=8)
    assert env.next_state[0].tolist() == [0, 0, 0, 0, 0, 4, 0, 0]  # only down-right (5) leaves (0, 0)


def test_blocked_move_values_by_hand():
    # "WSE": from S, right is the goal (+1, terminal); left is the wall, up and down the edge: blocked,
    # reward -0.5, s' = s. Uniform exploration, one step an episode: Q(S, right) -> 1 and every blocked
    # move -> -0.5 + gamma * 1 = 0.49.
    grid = parse_map("WSE")
    res = train(grid, TrainConfig(episodes=20000, max_steps=1, epsilon=1.0, epsilon_decay=1.0, epsilon_min=1.0,
                                  rewards=Rewards(step=0, goal=1, wall=-0.5), seed=2))
    assert res.q[1].tolist() == pytest.approx([0.49, 1.0, 0.49, 0.49], abs=1e-6)
    assert set(res.episode_rewards.tolist()) == {-0.5, 1.0}
    assert not res.q[[0, 2]].any()  # the wall and the goal are never stood on


def test_a_blocked_move_does_not_end_the_episode():
    # "SWE": the goal is behind the wall, every move from S is blocked; each episode runs to the limit
    res = train(parse_map("SWE"), TrainConfig(episodes=50, max_steps=13, rewards=Rewards(wall=-1), seed=0))
    assert res.steps == 50 * 13 and res.episode_rewards.tolist() == [-13.0] * 50


def test_indoor_rewards_charge_a_bump_at_the_edge():
    res = train(parse_map("SE"), TrainConfig(episodes=3000, max_steps=1, epsilon=1.0, epsilon_decay=1.0,
                                             epsilon_min=1.0, rewards=INDOOR, gamma=0.5, seed=1))
    # left, up, down bump: -5 + 0.5 * 1000; right: +1000
    assert res.q[0].tolist() == pytest.approx([495.0, 1000.0, 495.0, 495.0], abs=1e-3)


def visits(res, env, alpha):
    """Visits of each (s, a) when every update has gamma 0 and a fixed reward r: Q = r (1 - (1 - alpha)^n)."""
    r = env.reward
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.log1p(-res.q / r) / math.log1p(-alpha)
    return np.rint(np.where(r != 0, n, 0)).astype(np.int64)


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_random_starts_draw_every_free_cell_uniformly(algo):
    grid = parse_map("STWTT\nTWOTT\nTTWET\nWTTTT", random_starts=True)
    rewards = Rewards(step=-1, obstacle=-3, goal=2, wall=-2)  # no zero reward: every visit is counted
    episodes, alpha = 20000, 1e-3
    cfg = TrainConfig(algo=algo, episodes=episodes, max_steps=1, alpha=alpha, gamma=0.0, epsilon=1.0,
                      epsilon_decay=1.0, epsilon_min=1.0, rewards=rewards, seed=4, starts="random")
    res = train(grid, cfg)
    env = GridWorld(grid, rewards=rewards)
    per_state = visits(res, env, alpha).sum(axis=1)  # one step an episode: the starts
    assert per_state.sum() == episodes
    free = np.isin(grid.tiles.reshape(-1), FREE)
    assert (per_state[~free] == 0).all()
    k = free.sum()
    expect, sd = episodes / k, math.sqrt(episodes * (1 / k) * (1 - 1 / k))
    assert (np.abs(per_state[free] - expect) < 5 * sd).all(), per_state[free]
    assert train(grid, cfg).q.tolist() == res.q.tolist()  # reproducible by the seed


def test_fixed_starts_start_only_at_the_start():
    grid = parse_map("TTWTT\nTSWET")
    res = train(grid, TrainConfig(episodes=500, max_steps=1, alpha=0.5, gamma=0.0, epsilon=1.0,
                                  rewards=Rewards(step=-1), seed=0))
    assert res.q.any(axis=1).tolist() == [s == grid.state(*grid.start) for s in range(grid.n_states)]


def greedy_length(grid, q, acts, a, b):
    """The length of the greedy path from (a, b) (docs/spec.md 11.4), None when it fails."""
    seen = {(a, b)}
    for steps in range(1, grid.n_states + 1):
        a, b = move(grid, acts, a, b, int(np.argmax(q[grid.state(a, b)])))
        tile = grid.tiles[a, b]
        if tile == Tile.E:
            return steps
        if tile == Tile.O or (a, b) in seen:
            return None
        seen.add((a, b))
    return None


def optimal_starts(grid, q, n_actions=4):
    """(optimal, reachable): free cells whose greedy path is a shortest one, among those that reach E."""
    acts = action_set(n_actions)
    dist = shortest_lengths(grid, acts)
    cells = [(a, b) for a, b in grid.free_cells() if dist[a, b] > 0]
    return sum(greedy_length(grid, q, acts, a, b) == dist[a, b] for a, b in cells), len(cells)


def test_random_starts_learn_a_shortest_path_from_every_cell_of_indoor11x11():
    grid = load_map("indoor11x11")
    res = train(grid, TrainConfig(episodes=4000, rewards=INDOOR, gamma=0.99, seed=0, starts="random"))
    optimal, cells = optimal_starts(grid, res.q)
    assert optimal == cells, (optimal, cells)
    fixed = train(grid, TrainConfig(episodes=4000, rewards=INDOOR, gamma=0.99, seed=0))
    assert optimal_starts(grid, fixed.q)[0] < cells  # from one start, some cells are never learned


def test_a_256x256_wall_map_trains():
    rng = np.random.default_rng(5)
    grid = random_map(256, 256, rng, obstacle_density=0.25, obstacle=Tile.W)
    res = train(grid, TrainConfig(episodes=20, max_steps=500, rewards=WAREHOUSE, starts="random", seed=1))
    assert res.q.shape == (65536, 4) and res.steps <= 20 * 500
    walls = (grid.tiles.reshape(-1) == Tile.W)
    assert not res.q[walls].any() and res.q[~walls].any()


def test_starts_field_is_checked():
    with pytest.raises(FieldError) as err:
        TrainConfig(starts="anywhere")
    assert err.value.field == "starts"
    assert TrainConfig().starts == "fixed" and TrainConfig().as_dict()["starts"] == "fixed"


@pytest.mark.parametrize("name, kwargs, steps, q_sum, returns", [
    ("thesis4x4", dict(algo="q", episodes=2000, slippery=True, seed=7), 32208, 7.159758841055217, 323.0),
    ("thesis4x4", dict(algo="sarsa", episodes=2000, slippery=True, seed=7), 42805, 6.777283716585999, 347.0),
    ("frozenlake8x8", dict(algo="double", episodes=3000, slippery=True, seed=3, n_actions=8), 74466, 0.2559745,
     6.0),
    ("warehouse8x8", dict(episodes=1500, rewards=WAREHOUSE, seed=5), 7697, 1191.1948182301758, 108043.0),
])
def test_runs_without_walls_or_random_starts_are_those_of_before(name, kwargs, steps, q_sum, returns):
    # the numbers of sw/train.py before walls and exploring starts (commit 48fdfd9), exactly
    res = train(load_map(name), TrainConfig(**kwargs))
    assert (res.steps, float(res.q.sum()), float(res.episode_rewards.sum())) == (steps, q_sum, returns)
