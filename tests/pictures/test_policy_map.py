"""Policy maps (qaccel.pictures.policy_map): what is drawn is the table's greedy policy, checked against
hand-worked cases and the thesis Fig 3.9 table read in its own (Gymnasium) column order; and
``qaccel train`` / ``qaccel learn -o`` write the map beside their table."""

import numpy as np
import pytest

from qaccel.cli import main
from qaccel.maps import load_map, parse_map
from qaccel.pictures.policy_map import policy_data, policy_map, policy_png
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tiles import Tile

PNG = b"\x89PNG\r\n\x1a\n"
#: Gymnasium FrozenLake's columns Left, Down, Right, Up as our codes (docs/spec.md section 3: left 0,
#: right 1, up 2, down 3).
GYM_COLUMN_TO_CODE = {0: 0, 1: 3, 2: 1, 3: 2}


def test_thesis_fig39_map_shows_its_argmax(tmp_path, thesis_q):
    grid = load_map("thesis4x4")
    drawn = policy_map(grid, thesis_q, tmp_path / "fig39.png", "thesis Fig 3.9")
    assert (tmp_path / "fig39.png").read_bytes()[:8] == PNG
    holes_and_goal = {5, 7, 11, 12, 15}                      # H H H H G of SFFF FHFH FFFH HFFG
    want = [None if s in holes_and_goal else GYM_COLUMN_TO_CODE[int(np.argmax(FIG_3_9_GYM[s]))]
            for s in range(16)]
    assert drawn.greedy == want
    assert drawn.greedy[0] == 0                              # left at the start: the bump of Table 3.3
    assert drawn.row_max == pytest.approx(FIG_3_9_GYM.max(axis=1).tolist())
    assert drawn.ties == {}                                  # the table has no tie off the terminal cells


def test_ties_are_marked_with_every_maximal_action_and_the_lowest_code_drawn():
    grid = parse_map("STT\nTOE", "ties")
    q = np.zeros((6, 4))
    q[0] = [0.5, 0.5, 0.1, 0.5]        # tie of left, right, down: the lowest code, left, is the policy
    q[1] = [0.2, 0.3, 0.9, 0.1]        # no tie: up
    # q[2] and q[3] stay all zero: every action ties
    q[4] = [1, 1, 1, 1]                # an obstacle: no arrow, no tie mark
    drawn = policy_data(grid, q)
    assert drawn.greedy == [0, 2, 0, 0, None, None]
    assert drawn.ties == {0: (0, 1, 3), 2: (0, 1, 2, 3), 3: (0, 1, 2, 3)}


def test_eight_actions_and_a_bad_shape(tmp_path):
    grid = load_map("frozenlake8x8")
    q = np.random.default_rng(5).normal(size=(64, 8))
    drawn = policy_map(grid, q, tmp_path / "p8.png")
    live = [s for s in range(64) if Tile(int(grid.tiles.reshape(-1)[s])) not in (Tile.O, Tile.E)]
    assert [drawn.greedy[s] for s in live] == [int(np.argmax(q[s])) for s in live]
    assert all(drawn.greedy[s] is None for s in set(range(64)) - set(live))
    assert drawn.n_actions == 8 and (tmp_path / "p8.png").read_bytes()[:8] == PNG
    with pytest.raises(ValueError, match="shape"):
        policy_data(grid, q[:, :5])


def test_file_name_beside_the_table():
    assert policy_png("out/Q.npy").as_posix() == "out/Q.policy.png"
    assert policy_png("out/Q").as_posix() == "out/Q.policy.png"   # numpy.save appends .npy


def test_train_and_learn_write_the_map_beside_their_table(tmp_path, capsys):
    assert main(["train", "--map", "thesis4x4", "-o", str(tmp_path / "t.npy"), "--episodes", "300", "--quiet"]) == 0
    assert (tmp_path / "t.policy.png").read_bytes()[:8] == PNG
    assert main(["train", "--map", "thesis4x4", "-o", str(tmp_path / "n.npy"), "--episodes", "50", "--quiet",
                 "--no-plots"]) == 0
    assert not (tmp_path / "n.policy.png").exists()
    assert main(["learn", "--map", "thesis4x4", "--episodes", "200", "-o", str(tmp_path / "l"), "--rows", "0"]) == 0
    assert (tmp_path / "l.policy.png").read_bytes()[:8] == PNG
    assert "l.policy.png" in capsys.readouterr().out
