"""docs/spec.md section 11 in the contract and the two models, on hand-worked cases: cell names,
breadth-first shortest lengths, exploring starts, walls in sw.model, R_W and random ties in sw.learn.

The expectations are worked out by hand in the comments (or, for the PRNG draws, by an independent
numpy xorshift32), not by calling the code under test twice."""

import numpy as np
import pytest

from qaccel.actions import action_set
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig
from qaccel.maps import (cell_name, exploring_start, parse_cell_name, parse_map, shortest_lengths)
from qaccel.record import Record
from qaccel.tiles import Tile, tile_bits
from sw.learn import learn
from sw.model import run

L, R, U, D = 0, 1, 2, 3  # 4-action codes


def np_xorshift32(x):
    """xorshift32 on numpy uint32 (wrap-around arithmetic): independent of qaccel.prng."""
    x = np.uint32(x)
    with np.errstate(over="ignore"):
        x ^= np.uint32(x << np.uint32(13))
        x ^= np.uint32(x >> np.uint32(17))
        x ^= np.uint32(x << np.uint32(5))
    return int(x)


@pytest.mark.parametrize("cell, name", [((0, 0), "A1"), ((4, 7), "E8"), ((25, 0), "Z1"), ((26, 0), "AA1"),
                                        ((27, 1), "AB2"), ((701, 0), "ZZ1"), ((702, 9), "AAA10")])
def test_cell_names_are_spreadsheet_rows_and_columns_from_one(cell, name):
    assert cell_name(*cell) == name
    assert parse_cell_name(name) == cell


@pytest.mark.parametrize("bad", ["", "A", "1", "a1", "A0", "1A"])
def test_a_bad_cell_name_is_a_user_error(bad):
    with pytest.raises(UserError):
        parse_cell_name(bad)


def test_shortest_lengths_go_around_a_wall():
    # S T T      S -> (0,1) -> (0,2) -> (1,2) -> (2,2) -> (2,1) -> E(2,0): 6 steps
    # W W T
    # E T T
    grid = parse_map("STT\nWWT\nETT")
    dist = shortest_lengths(grid, action_set(4))
    assert dist.tolist() == [[6, 5, 4], [-1, -1, 3], [0, 1, 2]]


def test_an_obstacle_is_never_entered_and_a_walled_off_goal_is_unreachable():
    grid = parse_map("STOE\nTTWT")
    # E(0,3) is reached only from (1,3), which only (0,3) itself touches: nothing free reaches it.
    assert shortest_lengths(grid, action_set(4)).tolist() == [[-1, -1, -1, 0], [-1, -1, -1, 1]]


def test_eight_actions_pass_diagonally_between_two_walls():
    grid = parse_map("SW\nWE")
    assert shortest_lengths(grid, action_set(4))[0, 0] == -1
    assert shortest_lengths(grid, action_set(8))[0, 0] == 1


def test_walls_widen_the_tile_codes_to_three_bits():
    assert tile_bits(parse_map("SE").tiles) == 2
    assert tile_bits(parse_map("SWE").tiles) == 3
    assert int(Tile.W) == 0b100


@pytest.mark.parametrize("text, needle", [
    ("WE", "no start"), ("SEW\nWWX", "unknown tile 'X'")])
def test_wall_map_errors(text, needle):
    with pytest.raises(UserError, match=needle):
        parse_map(text, "m.txt")


def test_a_start_or_goal_on_a_wall_is_refused():
    with pytest.raises(UserError, match=r"start \(0,1\) is on a wall"):
        parse_map("TWE", "m.txt", start=(0, 1))
    with pytest.raises(UserError, match=r"goal \(0,1\) is on a wall"):
        parse_map("SWE", "m.txt", goals=[(0, 1)])


def test_exploring_start_draws_until_a_free_cell():
    # the first draw of seed 1 is 0x00042021: a = (4 * 4) >> 16 = 0, b = (0x2021 * 4) >> 16 = 0 -> (0, 0)
    r1 = np_xorshift32(1)
    assert r1 == 0x00042021
    grid = parse_map("TTTT\nTTTT\nTTTT\nTTTE", random_starts=True)
    x, cell, draws = exploring_start(1, grid)
    assert (x, cell, draws) == (r1, (0, 0), 1)
    # a wall on (0, 0): the second draw, 0x04080601, names (0, 0) again (small seeds' first draws
    # are poor); the third decides
    walled = parse_map("WTTT\nTTTT\nTTTT\nTTTE", random_starts=True)
    r2 = np_xorshift32(r1)
    assert r2 == 0x04080601
    r3 = np_xorshift32(r2)
    third = (((r3 >> 16) * 4) >> 16, ((r3 & 0xFFFF) * 4) >> 16)
    assert third != (0, 0)
    assert exploring_start(1, walled) == (r3, third, 3)


def test_exploring_start_falls_back_to_the_first_free_cell_after_sixteen_draws():
    # 256 x 256 walls but (200, 100) free and E at (255, 255): 16 draws all but surely hit walls
    tiles = np.full((256, 256), Tile.W, dtype=np.uint8)
    tiles[200, 100] = Tile.T
    tiles[255, 255] = Tile.E
    grid = parse_map("\n".join("".join(Tile(int(c)).name for c in row) for row in tiles), random_starts=True)
    assert grid.start == (200, 100)  # no S: the first free cell stands in
    x, cell, draws = exploring_start(7, grid)
    expect = 7
    for _ in range(16):
        expect = np_xorshift32(expect)
    assert (x, cell, draws) == (expect, (200, 100), 16)


def test_a_move_into_a_wall_is_blocked_and_the_episode_goes_on():
    # S W E: the policy says right (into the wall) from S: blocked every step, truncated on S.
    grid = parse_map("SWE")
    q = np.zeros((3, 4))
    q[:, R] = 1.0
    assert run(grid, q, 2, 5) == [Record.of(0, Tile.S, 5), Record.of(1, Tile.S, 5)]


def test_a_blocked_move_is_rewarded_r_wall_by_hand():
    # One step from S with a zero table: argmax -> left (code 0), off the grid: blocked, R_W.
    # indoor rewards at W 16: F = 4, R_W = -5 * 16 = -80; t = -80 + 0;
    # new = 0 + floor(6554 * -80 / 65536) = floor(-8.0005) = -9.
    grid = parse_map("SWE")
    cfg = LearnConfig.make(1, 1, rewards="indoor", epsilon_start=0, epsilon_min=0)
    assert (cfg.q_frac, cfg.r_wall, cfg.r_step) == (4, -80, -16)
    res = learn(grid, cfg)
    assert res.q[0].tolist() == [-9, 0, 0, 0]
    # From a table that prefers right (into the wall): t = -80 + floor(64881 * 1 / 65536) = -80,
    # new = 1 + floor(6554 * (-80 - 1) / 65536) = 1 + floor(-8.1005) = -8.
    q0 = np.zeros((3, 4), dtype=np.int64)
    q0[0, R] = 1
    assert learn(grid, cfg, q_init=q0).q[0].tolist() == [0, -8, 0, 0]


def test_the_wall_reward_defaults_to_the_step_reward():
    cfg = LearnConfig.make(1, 1, rewards="warehouse")
    assert cfg.r_wall == cfg.r_step


def test_random_ties_take_the_drawn_one_of_the_maximal_actions():
    # E over S: from a zero table every action ties. Lowest: left, a bump, forever.
    # Random: the first draw of seed 1 is 0x00042021, (r >> 16) & 7 = 4, k = 4:
    # j = (4 * 4) >> 3 = 2 -> the third tied action, code 2 = up -> E in one step.
    grid = parse_map("E\nS")
    base = dict(epsilon_start=0, epsilon_min=0)
    lowest = learn(grid, LearnConfig.make(1, 3, **base))
    drawn = learn(grid, LearnConfig.make(1, 3, ties="random", **base))
    assert lowest.records == [Record.of(0, Tile.S, 3)]
    assert drawn.records == [Record.of(0, Tile.E, 1)]


def test_random_ties_let_a_zero_table_find_the_goal_of_the_tutorials_4x4():
    # The tutorial's deterministic 4x4 with a goal-only reward and greedy choices: with the
    # lowest code winning every tie the agent bumps left at the start forever.
    grid = parse_map("SFFF\nFHFH\nFFFH\nHFFG")
    base = dict(epsilon_start=0, epsilon_min=0)
    lowest = learn(grid, LearnConfig.make(200, 100, **base))
    drawn = learn(grid, LearnConfig.make(200, 100, ties="random", **base))
    assert not any(r.reward for r in lowest.records)
    assert any(r.reward for r in drawn.records)


def test_random_starts_in_the_model_begin_each_episode_at_a_drawn_free_cell():
    grid = parse_map("TTT\nTWT\nTTE", random_starts=True)
    q = np.zeros((9, 4))
    trace = []
    run(grid, q, 30, 1, starts="random", trace=trace)
    # max_steps 1 with a zero table (left): each episode's one step starts at the drawn cell
    x = 1
    for step in trace:
        x, cell, _ = exploring_start(x, grid)
        x = np_xorshift32(x)  # the step's own advance
        a, b = cell
        assert (step.a, step.b) == (a, max(b - 1, 0) if grid.tiles[a, max(b - 1, 0)] != Tile.W else b)


def test_a_one_cell_map_has_no_room_for_a_start_and_a_goal():
    # 1x1: "E" has no free cell to start from, "S" or "T" no goal; each is refused, never run.
    with pytest.raises(UserError, match="no free cell"):
        parse_map("E", "m.txt", random_starts=True)
    with pytest.raises(UserError, match="no start"):
        parse_map("E", "m.txt")
    for letter in "ST":
        with pytest.raises(UserError, match="no goal"):
            parse_map(letter, "m.txt", random_starts=True)
    # the smallest maps that run: 1x2, the goal one step away or behind a wall
    assert shortest_lengths(parse_map("SE"), action_set(4)).tolist() == [[1, 0]]
    grid = parse_map("SWE")
    assert shortest_lengths(grid, action_set(4)).tolist() == [[-1, -1, 0]]
