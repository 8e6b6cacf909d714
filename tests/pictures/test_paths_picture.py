"""The greedy-paths picture (qaccel.pictures.paths): the arrows are the table's argmax on the free cells,
the marked cells those whose path is not optimal, the heat map each path's length minus the shortest,
all checked against hand-worked maps and tables."""

import numpy as np

from qaccel.maps import load_map, parse_map
from qaccel.pictures.paths import paths_data, paths_picture
from sw.paths import plan

from conftest import q_for_actions, random_q

PNG = b"\x89PNG\r\n\x1a\n"
L, R, U, D = 0, 1, 2, 3


def test_a_detour_a_loop_and_walls(tmp_path):
    # S T T     A1 down, B1 right, B2 up, A2 right, A3 down, B3 down: 6 steps from A1 where 4 do (+2),
    # T T T     5 from B1 where 3 do (+2), 4 from B2 where 2 do (+2); C1 left into the edge: a loop;
    # T W E     C2 is a wall
    grid = parse_map("STT\nTTT\nTWE", "detour")
    actions = [D, R, D,
               R, U, D,
               L, L, L]
    q = q_for_actions(grid, 4, actions)
    drawn = paths_picture(grid, q, plan(grid, q), tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:8] == PNG and drawn.path == str(tmp_path / "p.png")
    assert drawn.greedy == [D, R, D, R, U, D, L, None, None]
    assert drawn.excess == [2, 0, 0, 2, 2, 0, None, None, None]
    assert drawn.failed == [(2, 0)]
    assert drawn.not_optimal == [(0, 0), (1, 0), (1, 1), (2, 0)]
    assert drawn.goals == [(2, 2)]


def test_every_failed_cell_is_marked_and_has_no_excess():
    grid = load_map("indoor11x11")
    q = random_q(grid, 8, 3)
    p = plan(grid, q)
    drawn = paths_data(grid, q, p)
    free = set(grid.free_cells())
    assert {grid.state(*c) for c in free} == {s for s, g in enumerate(drawn.greedy) if g is not None}
    assert all(drawn.greedy[grid.state(*c)] == int(np.argmax(q[grid.state(*c)])) for c in free)
    assert set(drawn.failed) <= set(drawn.not_optimal) <= free
    assert all(drawn.excess[grid.state(*c)] is None for c in drawn.failed)
    assert sum(e == 0 for e in drawn.excess if e is not None) == len(p.optimal)


def test_a_map_without_a_reachable_goal_is_drawn(tmp_path):
    grid = parse_map("STO\nOOE", "sealed")
    q = q_for_actions(grid, 4, R)
    drawn = paths_picture(grid, q, plan(grid, q), tmp_path / "s.png")
    assert drawn.failed == [(0, 0), (0, 1)] and drawn.excess == [None] * 6
    assert (tmp_path / "s.png").read_bytes()[:8] == PNG
