"""The map options of docs/spec.md sections 11.2 and 11.5 on the command line (``--goal``, ``--starts``,
``--cell-size``, ``--goal-xy``, ``--start-xy``, ``--scen``, ``--scen-index``), ``learn``'s ``--reward-wall``
and ``--ties``, ``train``'s ``--starts`` and ``--reward-wall``, and the warnings of section 11.7; each run is
compared with the model run by hand, each bad input is exit 2 naming its flag or file."""

import json
from pathlib import Path

import numpy as np
import pytest

from qaccel.cli import build_parser, main
from qaccel.commands.learn import make_config
from qaccel.learnconfig import LearnConfig
from qaccel.maps import MapOptions, load_map
from qaccel.record import Record
from qaccel.rewards import Rewards
from sw.learn import learn
from sw.model import run as model_run

MAPS = Path(__file__).resolve().parents[1] / "maps"
MAZE = str(MAPS / "movingai" / "maze-32-32-2.map")
SCEN = str(MAPS / "movingai" / "maze-32-32-2.map.scen")
TURTLE = str(MAPS / "ros" / "turtlebot3_world.yaml")


def status(argv, capsys):
    """``(exit status, stdout, stderr)`` of ``qaccel ARGV`` (argparse's exit included)."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def learn_json(capsys, *argv):
    code, out, err = status(["learn", *argv, "--json"], capsys)
    assert code == 0, err
    return json.loads(out), err


def same_run(out, want):
    assert [Record.from_dict(d) for d in out["episodes"]] == want.records
    assert out["q"] == want.q.tolist() and out["policy"] == list(want.policy)


def test_learn_on_the_maze_with_random_starts(capsys):
    out, _ = learn_json(capsys, "--map", MAZE, "--goal", "1,1", "--starts", "random", "--episodes", "50")
    grid = load_map(MAZE, opts=MapOptions(goals=((1, 1),), random_starts=True))
    same_run(out, learn(grid, LearnConfig.make(50, grid=grid, starts="random")))
    assert len(out["q"]) == 32 * 32


def test_learn_with_a_scenario_and_ties(capsys):
    argv = ["--map", MAZE, "--scen", SCEN, "--scen-index", "1", "--episodes", "3", "--max-steps", "300",
            "--ties", "random", "--reward-wall", "-0.5", "--rewards", "warehouse"]
    out, _ = learn_json(capsys, *argv)
    grid = load_map(MAZE, opts=MapOptions(scen=SCEN, scen_index=1))
    assert grid.start == (31, 1) and grid.tiles[31, 31] == 3  # problem 1: x 1, y 31 to x 31, y 31
    cfg = LearnConfig.make(3, 300, grid=grid, ties="random", rewards=Rewards(-1, -20, 100, -0.5))
    assert cfg.r_wall == -0.5 * 2 ** cfg.q_frac != cfg.r_step
    same_run(out, learn(grid, cfg))


def test_learn_on_the_turtlebot_map_in_metres(capsys):
    argv = ["--map", TURTLE, "--cell-size", "0.2", "--goal-xy", "0.51,0.51", "--start-xy", "-1.49,-0.51",
            "--episodes", "2", "--max-steps", "50"]
    out, _ = learn_json(capsys, *argv)
    grid = load_map(TURTLE, opts=MapOptions(cell_size=0.2, goal_xy=((0.51, 0.51),), start_xy=(-1.49, -0.51)))
    # (-1.49, -0.51): pixel column floor(8.51 / 0.05) = 170, row 383 - floor(9.49 / 0.05) = 194: cell (48, 42)
    assert grid.start == (48, 42) and (grid.rows, grid.cols) == (96, 96)
    same_run(out, learn(grid, LearnConfig.make(2, 50, grid=grid)))


@pytest.mark.parametrize("extra, wall", [
    ([], 0.0), (["--reward-step", "-0.25"], -0.25), (["--rewards", "indoor"], -5.0),
    (["--rewards", "indoor", "--reward-step", "-2"], -5.0), (["--rewards", "indoor", "--reward-wall", "-2"], -2.0),
    (["--reward-wall", "0.5"], 0.5)])
def test_reward_wall_follows_the_step_unless_given(extra, wall):
    """Without --reward-wall a blocked move earns the step reward, --reward-step included (docs/spec.md
    section 11.1); the indoor preset names its own (-5)."""
    args = build_parser().parse_args(["learn", "--map", "thesis4x4", "--episodes", "1", *extra])
    cfg = make_config(args, load_map("thesis4x4"))
    assert cfg.r_wall == wall * 2 ** cfg.q_frac


@pytest.mark.parametrize("extra, needle", [
    (["--reward-wall", "nan"], "--reward-wall nan"),
    (["--reward-wall", "5", "--q-frac", "14"], "--reward-wall 5"),
    (["--reward-wall", "x"], "--reward-wall"),
    (["--ties", "first"], "--ties"),
    (["--starts", "some"], "--starts"),
])
def test_learn_bad_options(capsys, extra, needle):
    code, _, err = status(["learn", "--map", "thesis4x4", "--episodes", "2", *extra], capsys)
    assert code == 2 and needle in err and "Traceback" not in err, err


def _map_40(tmp_path):
    path = tmp_path / "big-40.map"
    path.write_text("type octile\nheight 40\nwidth 40\nmap\n" + ("." * 40 + "\n") * 40)
    return str(path)


def test_a_map_beyond_the_backend_is_refused(tmp_path, capsys):
    big = _map_40(tmp_path)
    code, _, err = status(["learn", "--map", big, "--goal", "39,39", "--start", "0,0", "--episodes", "1",
                           "--backend", "amaranth"], capsys)
    assert code == 2 and "40x40" in err and "32x32" in err and "amaranth" in err, err
    q = tmp_path / "q.npy"
    np.save(q, np.zeros((1600, 4)))
    code, _, err = status(["sim", "--map", big, "--goal", "39,39", "--start", "0,0", "--qtable", str(q),
                           "--episodes", "1", "--max-steps", "5", "--backend", "iverilog"], capsys)
    assert code == 2 and "40x40" in err and "32x32" in err, err


@pytest.mark.parametrize("command", ["learn", "sim", "train"])
def test_start_with_random_starts_is_refused(tmp_path, capsys, command):
    extra = {"learn": ["--episodes", "1"], "sim": ["--qtable", "q.npy", "--episodes", "1", "--max-steps", "1"],
             "train": ["-o", str(tmp_path / "q.npy"), "--episodes", "1"]}[command]
    for start in (["--start", "1,0"], ["--start-xy", "0,0"]):
        code, _, err = status([command, "--map", "thesis4x4", *start, "--starts", "random", *extra], capsys)
        assert code == 2 and start[0] in err and "--starts random" in err and "Traceback" not in err, err


@pytest.mark.parametrize("extra, needles", [
    (["--cell-size", "0.2"], ["--cell-size", "only for ROS maps", "text map"]),
    (["--goal-xy", "1,1"], ["--goal-xy", "only for ROS maps"]),
    (["--goal-xy", "1"], ["--goal-xy", "X,Y"]),
    (["--goal-xy", "1,inf"], ["--goal-xy", "finite"]),
    (["--scen", "x.scen"], ["--scen", "only for Moving AI maps"]),
    (["--goal", "1"], ["--goal '1'", "A,B"]),
    (["--goal", "9,0"], ["--goal 9,0", "outside the 4x4 grid"]),
    (["--goal", "0,0"], ["no start"]),  # the S becomes E
    (["--scen-index", "2"], ["--scen-index", "only for Moving AI maps"]),
])
def test_map_options_bad_on_a_text_map(capsys, extra, needles):
    code, _, err = status(["learn", "--map", "thesis4x4", "--episodes", "1", *extra], capsys)
    assert code == 2 and all(n in err for n in needles) and "Traceback" not in err, err


@pytest.mark.parametrize("argv, needles", [
    (["--map", MAZE, "--goal", "0,0", "--start", "1,1"], ["--goal 0,0", "wall"]),
    (["--map", MAZE, "--goal", "1,1", "--start", "0,1"], ["--start 0,1", "wall"]),
    (["--map", MAZE, "--goal", "1,1"], ["maze-32-32-2.map", "no start"]),
    (["--map", MAZE, "--scen", SCEN, "--scen-index", "3"], ["--scen-index 3", "3 problems (0..2)"]),
    (["--map", MAZE, "--scen", SCEN, "--start", "1,1"], ["--start and --scen"]),
    (["--map", TURTLE, "--goal", "0,0", "--start", "1,1"], ["384x384", "256x256"]),
    (["--map", TURTLE, "--cell-size", "0.12", "--goal", "0,0"], ["--cell-size 0.12", "resolution 0.05"]),
    (["--map", TURTLE, "--cell-size", "0.2", "--goal-xy", "50,0", "--starts", "random"], ["--goal-xy 50,0", "outside"]),
    (["--map", TURTLE, "--cell-size", "0.2", "--goal-xy", "-10,-10", "--starts", "random"], ["--goal-xy -10,-10", "wall"]),
    (["--map", TURTLE, "--cell-size", "0.2", "--goal-xy", "0.51,0.51"], ["no start"]),
    (["--map", TURTLE, "--scen", SCEN, "--cell-size", "0.2"], ["--scen", "only for Moving AI maps"]),
])
def test_robot_maps_bad_input(capsys, argv, needles):
    code, _, err = status(["learn", *argv, "--episodes", "1"], capsys)
    assert code == 2 and all(n in err for n in needles) and "Traceback" not in err, err


def test_sim_with_random_starts_matches_the_model(tmp_path, capsys):
    q = np.random.default_rng(5).normal(size=(32 * 32, 4))
    path = tmp_path / "q.npy"
    np.save(path, q)
    code, out, err = status(["sim", "--map", MAZE, "--goal", "1,1", "--goal", "31,31", "--starts", "random",
                             "--qtable", str(path), "--episodes", "20", "--max-steps", "40", "--epsilon", "9000",
                             "--seed", "7", "--json"], capsys)
    assert code == 0, err
    grid = load_map(MAZE, opts=MapOptions(goals=((1, 1), (31, 31)), random_starts=True))
    want = model_run(grid, q, 20, 40, 9000, 7, starts="random")
    got = [Record.from_dict(d) for d in json.loads(out)["episodes"]]
    assert got == want and got != model_run(grid.with_start((1, 2)), q, 20, 40, 9000, 7)


def test_train_options_reach_the_config(tmp_path, capsys):
    out = tmp_path / "q.npy"
    code, _, err = status(["train", "--map", MAZE, "--goal", "1,1", "--starts", "random", "--reward-wall", "-0.5",
                           "-o", str(out), "--episodes", "20", "--max-steps", "30", "--no-plots", "--quiet"], capsys)
    assert code == 0, err
    log = json.loads((tmp_path / "q.log.json").read_text())
    assert log["config"]["starts"] == "random"
    assert log["config"]["rewards"] == {"step": 0, "obstacle": 0, "goal": 1, "wall": -0.5}
    assert (log["rows"], log["cols"]) == (32, 32) and np.load(out).shape == (1024, 4)
    code, _, err = status(["train", "--map", "thesis4x4", "-o", str(out), "--reward-wall", "inf"], capsys)
    assert code == 2 and "--reward-wall inf" in err, err


# ---------------------------------------------------------------- docs/spec.md section 11.7

def test_learn_warns_when_no_episode_reaches_a_goal(capsys):
    # one step: the zero table's greedy action is 0 (left), a bump at A1: a loop where it stands
    code, out, err = status(["learn", "--map", "thesis4x4", "--episodes", "1", "--max-steps", "1", "--quiet"], capsys)
    assert code == 0 and out == ""
    assert err.splitlines() == ["qaccel learn: warning: no episode reached a goal",
                                "qaccel learn: warning: the greedy path from A1 fails (a loop at A1)"]


def test_goal_on_an_obstacle_is_allowed(capsys):
    """docs/spec.md section 11.5 refuses a goal on a wall or outside the grid; an O may become E."""
    out, _ = learn_json(capsys, "--map", "thesis4x4", "--goal", "1,1", "--episodes", "5")
    grid = load_map("thesis4x4", opts=MapOptions(goals=((1, 1),)))
    assert grid.letters()[1] == "TETO"
    same_run(out, learn(grid, LearnConfig.make(5, grid=grid)))


def text_map(tmp_path, text):
    path = tmp_path / f"{text.replace('/', '_')}.txt"
    path.write_text(text.replace("/", "\n") + "\n")
    return str(path)


#: Nothing is learned: the goal is worth 0 like everything else and epsilon is 0, so the table stays zero
#: and every greedy action is 0 (left).
NOTHING = ["--epsilon-start", "0", "--epsilon-min", "0", "--reward-goal", "0"]


def test_learn_warns_about_a_greedy_path_into_an_obstacle(tmp_path, capsys):
    # O S E: from S (A2) left lands on the O at A1
    code, _, err = status(["learn", "--map", text_map(tmp_path, "OSE"), "--episodes", "3", *NOTHING, "--rows", "0"],
                          capsys)
    assert code == 0
    assert err.splitlines() == ["qaccel learn: warning: no episode reached a goal",
                                "qaccel learn: warning: the greedy path from A2 fails (an obstacle at A1)"]


def test_learn_is_silent_when_the_greedy_path_reaches_the_goal(tmp_path, capsys):
    code, out, err = status(["learn", "--map", text_map(tmp_path, "STE/TTT"), "--episodes", "100", "--rows", "0"],
                            capsys)
    assert code == 0 and "warning" not in err, err
    assert "success rate" in out


def test_learn_with_random_starts_warns_per_free_cell(tmp_path, capsys):
    # TTE with the zero table (the goal is worth 0, epsilon 0: nothing is learned, every greedy action is
    # left): A1 bumps (a loop at A1), A2 goes to A1 and bumps; both can reach E, both fail
    argv = ["learn", "--map", text_map(tmp_path, "TTE"), "--starts", "random", "--episodes", "2", *NOTHING, "--quiet"]
    code, _, err = status(argv, capsys)
    assert code == 0
    assert err.splitlines() == [
        "qaccel learn: warning: no episode reached a goal",
        "qaccel learn: warning: the greedy path from A1 fails (a loop at A1); it fails from 2 of the 2 free cells "
        "that can reach a goal"]


def test_learn_eight_runs_warn_once_per_kind(capsys):
    code, _, err = status(["learn", "--map", "thesis4x4", "--episodes", "1", "--max-steps", "1", "--agents", "8",
                           "--quiet"], capsys)
    assert code == 0
    assert err.splitlines() == [
        "qaccel learn: warning: run 0: no episode reached a goal; also in run(s) 1, 2, 3, 4, 5, 6, 7",
        "qaccel learn: warning: run 0: the greedy path from A1 fails (a loop at A1); also in run(s) 1, 2, 3, 4, 5, "
        "6, 7"]


def test_train_warns_about_its_greedy_path(tmp_path, capsys):
    argv = ["train", "--map", text_map(tmp_path, "TTE"), "--starts", "random", "--episodes", "1", "--max-steps", "1",
            "--reward-goal", "0", "-o", str(tmp_path / "q.npy"), "--no-plots", "--quiet"]
    code, out, err = status(argv, capsys)
    assert code == 0 and out == ""
    assert err.splitlines() == [
        "qaccel train: warning: the greedy path from A1 fails (a loop at A1); it fails from 2 of the 2 free cells "
        "that can reach a goal"]
    code, _, err = status(["train", "--map", "thesis4x4", "--episodes", "3000", "--seed", "1",
                           "-o", str(tmp_path / "q.npy"), "--no-plots", "--quiet"], capsys)
    assert code == 0 and err == "", err
