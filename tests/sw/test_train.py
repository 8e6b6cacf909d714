"""sw/train.py and the ``qaccel train`` command: reproducibility, learning on thesis4x4, outputs, bad input."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from qaccel.tiles import Tile
from qaccel.record import Record
from qaccel.cli import build_parser, main
from qaccel.commands.train import FLAGS
from qaccel.errors import FieldError, UserError
from qaccel.maps import load_map, parse_map
from qaccel.rewards import Rewards
from sw.env import WAREHOUSE
from sw.model import run
from sw.plots import greedy_trace
from sw.train import TrainConfig, block_averages, run_paths, save_run, train

THESIS4X4 = load_map("thesis4x4")


def greedy_success(grid, q, episodes=10000, seed=2023, max_steps=100):
    records = run(grid, q, episodes, max_steps, slippery=True, seed=seed)
    return sum(r.reward for r in records) / episodes


@pytest.mark.parametrize("algo", ["q", "sarsa", "double"])
def test_reproducible_by_seed(algo):
    cfg = TrainConfig(algo=algo, episodes=300, slippery=True, seed=7)
    a, b = train(THESIS4X4, cfg), train(THESIS4X4, cfg)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.episode_rewards, b.episode_rewards)
    assert a.steps == b.steps
    other = train(THESIS4X4, TrainConfig(algo=algo, episodes=300, slippery=True, seed=8))
    assert not np.array_equal(a.q, other.q)


def test_progress_bar_does_not_change_the_result():
    cfg = TrainConfig(episodes=2500, slippery=True, seed=3)
    assert np.array_equal(train(THESIS4X4, cfg).q, train(THESIS4X4, cfg, progress=True).q)


def test_result_shapes_and_fields():
    res = train(THESIS4X4, TrainConfig(episodes=2500, seed=1, n_actions=8))
    assert res.q.shape == (16, 8) and res.q.dtype == np.float64
    assert res.episode_rewards.shape == (2500,)
    assert [c for c, _ in res.avg_reward_per_1000] == [1000, 2000, 2500]
    assert res.avg_reward_per_1000[2][1] == pytest.approx(res.episode_rewards[2000:].mean())
    assert res.config.max_steps == 100
    assert res.steps >= 2500 and res.seconds >= 0
    assert not res.q[[5, 7, 11, 12, 15]].any()  # terminal rows are never updated


def test_block_averages_by_hand():
    assert block_averages(np.array([1.0, 0.0, 1.0, 1.0, 0.0]), block=2) == [(2, 0.5), (4, 1.0), (5, 0.0)]


@pytest.mark.parametrize("algo", ["q", "sarsa", "double"])
def test_deterministic_reaches_goal_on_a_shortest_path(algo):
    res = train(THESIS4X4, TrainConfig(algo=algo, episodes=3000, seed=0))
    # 6 steps is the shortest path from (0, 0) to (3, 3) around the holes
    assert run(THESIS4X4, res.q, 1, 100) == [Record(0, Tile.E, 6, 1)]


def test_q_values_on_deterministic_map_match_discounted_return():
    # Q-learning converges to gamma^(d-1) for an action d steps from the goal (reward 1 at the goal).
    res = train(THESIS4X4, TrainConfig(episodes=10000, seed=0))
    assert res.q[14, 1] == pytest.approx(1.0, abs=1e-6)  # (3,2) right -> goal
    assert res.q[0].max() == pytest.approx(0.99 ** 5, abs=1e-3)


def test_slippery_greedy_success():
    # With the thesis hyperparameters (epsilon floor 0.01, constant alpha) about 1 seed in 6 is still
    # stuck in a poor policy after 10,000-20,000 slippery episodes; 100,000 (half a second) is safer.
    res = train(THESIS4X4, TrainConfig(episodes=100000, slippery=True, seed=0))
    assert greedy_success(THESIS4X4, res.q) >= 0.70


@pytest.mark.parametrize("algo", ["q", "sarsa", "double"])
def test_truncation_bootstraps(algo):
    # Map "SE" with a 1-step limit and always-random actions: every episode is one step from S.
    # Right lands on E (terminal, reward 1): Q(S, right) -> 1. Left, up and down bump and are cut by the
    # step limit; bootstrapping on truncation makes their target gamma * Q(S, .), which tends to
    # 0.99 * 1 for Q-learning (without bootstrapping they would stay 0).
    res = train(parse_map("SE"), TrainConfig(algo=algo, episodes=20000, max_steps=1, epsilon=1.0,
                                             epsilon_decay=1.0, epsilon_min=1.0, seed=0))
    assert res.q[0, 1] == pytest.approx(1.0, abs=1e-6)
    assert res.q[1].tolist() == [0.0] * 4
    if algo == "sarsa":  # on-policy: x = gamma * (1 + 3x) / 4 under the uniform policy -> x = 0.961
        assert res.q[0, 0] == pytest.approx(0.99 / 4 / (1 - 3 * 0.99 / 4), abs=0.01)
    else:
        assert res.q[0, 0] == pytest.approx(0.99, abs=1e-3)
        assert res.q[0, 2] == pytest.approx(0.99, abs=1e-3)


def test_warehouse_rewards_train_a_path():
    grid = load_map("warehouse8x8")
    res = train(grid, TrainConfig(episodes=3000, rewards=WAREHOUSE, seed=0))
    rec = run(grid, res.q, 1, 200)[0]
    assert rec.last_tile.name == "E"
    assert res.episode_rewards.min() >= -200 - 20  # at most 199 steps of -1 then a rack


@pytest.mark.parametrize("field, value", [
    ("episodes", 0), ("episodes", 2.5), ("alpha", 0.0), ("alpha", 1.5), ("alpha", float("nan")),
    ("gamma", -0.1), ("gamma", 1.01), ("epsilon", -0.5), ("epsilon", 2), ("epsilon_min", 1.5),
    ("epsilon_decay", 0), ("epsilon_decay", 1.2), ("algo", "ppo"), ("n_actions", 5), ("n_actions", 4.0),
    ("max_steps", 0), ("max_steps", "100"), ("seed", -1), ("seed", 2**32), ("rewards", "thesis"),
    ("alpha", True),
])
def test_bad_config_raises_field_error(field, value):
    with pytest.raises(FieldError) as err:
        TrainConfig(**{field: value})  # checked on construction, before any training
    assert err.value.field == field and err.value.value is value


def test_edge_configs_are_accepted():
    TrainConfig(episodes=1, alpha=1, gamma=0, epsilon=0, epsilon_min=1, epsilon_decay=1, max_steps=1,
                n_actions=8, seed=2**32 - 1, algo="double")
    cfg = TrainConfig(seed=np.uint32(7), episodes=np.int64(3), alpha=np.float32(0.5),
                      rewards=Rewards(goal=np.float64(2)))
    assert type(cfg.seed) is int and type(cfg.episodes) is int and type(cfg.alpha) is float
    assert type(cfg.rewards.goal) is float
    json.dumps(cfg.as_dict())  # numpy scalars would not serialise


@pytest.mark.parametrize("name", ["step", "obstacle", "goal"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), "1", None])
def test_rewards_must_be_finite(name, value):
    with pytest.raises(FieldError) as err:
        Rewards(**{name: value})
    assert err.value.field == "rewards." + name


def test_run_paths():
    assert run_paths("out/Q.npy") == run_paths("out/Q") == {
        "npy": Path("out/Q.npy"), "log": Path("out/Q.log.json"),
        "curve": Path("out/Q.curve.png"), "path": Path("out/Q.path.png")}
    assert run_paths("a.b")["log"].name == "a.b.log.json"  # as numpy.save: a.b -> a.b.npy


def test_save_run_writes_the_outputs(tmp_path):
    res = train(THESIS4X4, TrainConfig(episodes=1500, seed=4))
    log = save_run(THESIS4X4, res, tmp_path / "run.npy")
    assert np.array_equal(np.load(tmp_path / "run.npy"), res.q)
    assert json.loads((tmp_path / "run.log.json").read_text()) == json.loads(json.dumps(log))
    assert list(log) == ["map", "rows", "cols", "start", "config", "q_columns", "avg_reward_per_1000",
                         "steps", "seconds", "steps_per_second", "greedy_rollout"]
    assert log["map"] == "thesis4x4" and log["config"] == res.config.as_dict() and log["steps"] == res.steps
    assert log["greedy_rollout"] == greedy_trace(THESIS4X4, res.q, 100)[1]
    for name in ("run.curve.png", "run.path.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_save_run_without_plots_and_unwritable(tmp_path):
    res = train(THESIS4X4, TrainConfig(episodes=10, seed=4))
    save_run(THESIS4X4, res, tmp_path / "np", plots=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["np.log.json", "np.npy"]
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(UserError, match=str(blocker / "q.npy")):
        save_run(THESIS4X4, res, blocker / "q.npy")


# --- qaccel train ------------------------------------------------------------------------------------

def exit_status(argv):
    """The exit status of ``qaccel ARGV``: main's return value, or argparse's SystemExit code."""
    try:
        return main(argv)
    except SystemExit as exit:
        return exit.code


def test_cli_train_writes_outputs(tmp_path, capsys):
    out = tmp_path / "Q.npy"
    assert main(["train", "--map", "thesis4x4", "-o", str(out), "--episodes", "3000", "--seed", "1"]) == 0
    q = np.load(out)
    assert q.shape == (16, 4)
    log = json.loads((tmp_path / "Q.log.json").read_text())
    assert log["config"]["episodes"] == 3000 and log["config"]["seed"] == 1
    assert log["config"]["alpha"] == 0.1 and log["config"]["max_steps"] == 100
    assert [c for c, _ in log["avg_reward_per_1000"]] == [1000, 2000, 3000]
    assert log["steps"] > 3000 and log["greedy_rollout"]["last_tile"] == "E"
    for name in ("Q.curve.png", "Q.path.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "3000 :" in printed and "last tile E after 6 steps" in printed
    # the same seed gives the same table (the Q-table the CLI writes is the trainer's)
    assert np.array_equal(q, train(THESIS4X4, TrainConfig(episodes=3000, seed=1)).q)


def test_cli_train_options(tmp_path, capsys):
    out = tmp_path / "sub.npy"
    assert main(["train", "--map", "warehouse8x8", "-o", str(out), "--episodes", "500", "--algo", "sarsa",
                 "--actions", "8", "--rewards", "warehouse", "--reward-goal", "50", "--slippery",
                 "--alpha", "0.2", "--gamma", "0.9", "--epsilon-start", "0.5", "--epsilon-decay", "0.99",
                 "--epsilon-min", "0.05", "--max-steps", "30", "--no-plots", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert np.load(out).shape == (64, 8)
    cfg = json.loads((tmp_path / "sub.log.json").read_text())["config"]
    assert cfg["rewards"] == {"step": -1, "obstacle": -20, "goal": 50.0, "wall": -1}  # wall: the step's
    assert (cfg["algo"], cfg["alpha"], cfg["gamma"], cfg["epsilon"], cfg["epsilon_decay"],
            cfg["epsilon_min"], cfg["max_steps"], cfg["slippery"], cfg["n_actions"]) == (
        "sarsa", 0.2, 0.9, 0.5, 0.99, 0.05, 30, True, 8)
    assert not (tmp_path / "sub.curve.png").exists()


@pytest.mark.parametrize("argv, needle", [
    (["--episodes", "0"], "--episodes 0"),
    (["--alpha", "0"], "--alpha 0.0"),
    (["--alpha", "1.5"], "--alpha 1.5"),
    (["--gamma", "2"], "--gamma 2.0"),
    (["--epsilon-decay", "0"], "--epsilon-decay"),
    (["--epsilon-start", "-1"], "--epsilon-start -1.0"),
    (["--epsilon-min", "1.5"], "--epsilon-min 1.5"),
    (["--reward-step", "inf"], "--reward-step inf"),
    (["--reward-obstacle=-inf"], "--reward-obstacle -inf"),
    (["--max-steps", "0"], "--max-steps 0"),
    (["--seed", "-3"], "--seed -3"),
    (["--reward-goal", "nan"], "--reward-goal nan"),
    (["--seed", str(2**32)], f"--seed {2**32}"),
    (["--alpha", "fast"], "--alpha"),
    (["--actions", "6"], "--actions"),
    (["--algo", "ppo"], "--algo"),
])
def test_cli_bad_values_exit_2(tmp_path, capsys, argv, needle):
    assert exit_status(["train", "--map", "thesis4x4", "-o", str(tmp_path / "q.npy")] + argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "q.npy").exists()


def test_cli_unwritable_output(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("a file where a directory is needed")
    bad = blocker / "sub" / "q.npy"
    assert main(["train", "--map", "thesis4x4", "-o", str(bad), "--episodes", "10"]) == 2
    err = capsys.readouterr().err
    assert str(blocker / "sub") in err and "Traceback" not in err
    fresh = tmp_path / "new" / "dir" / "q.npy"  # missing parents are created
    assert main(["train", "--map", "thesis4x4", "-o", str(fresh), "--episodes", "10", "--quiet"]) == 0
    assert fresh.exists()
    (tmp_path / "adir.npy").mkdir()
    assert main(["train", "--map", "thesis4x4", "-o", str(tmp_path / "adir.npy"), "--episodes", "10"]) == 2
    assert "adir.npy" in capsys.readouterr().err


def test_cli_bad_map(tmp_path, capsys):
    assert main(["train", "--map", "nosuchmap", "-o", str(tmp_path / "q.npy")]) == 2
    assert "nosuchmap" in capsys.readouterr().err


def test_every_config_field_has_a_flag():
    """FLAGS (or the default --field-name) names a real option for every TrainConfig field, so a
    FieldError always reads as the flag the user typed."""
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["train"]
    options = {s for a in sub._actions for s in a.option_strings}
    fields = [f.name for f in dataclasses.fields(TrainConfig) if f.name != "rewards"]
    fields += ["rewards." + f.name for f in dataclasses.fields(Rewards)]
    for name in fields:
        assert FLAGS.get(name, "--" + name.replace("_", "-")) in options, name


def test_train_command_module_does_not_import_the_trainer():
    """qaccel --help imports every command module: numba and sw.train load only when training."""
    code = ("import sys, qaccel.commands.train; "
            "assert 'sw.train' not in sys.modules and 'numba' not in sys.modules, sorted(sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_cli_train_walls_and_random_starts(tmp_path):
    # the flags reach TrainConfig.starts and Rewards.wall; every free cell of a wall map then has a path
    grid_file = tmp_path / "walls.txt"
    grid_file.write_text("TTTW\nTWTT\nTWWT\nTTTE\n")  # no S: --starts random needs none
    out = tmp_path / "Q.npy"
    assert main(["train", "--map", str(grid_file), "-o", str(out), "--episodes", "2000", "--starts", "random",
                 "--rewards", "warehouse", "--reward-wall", "-3", "--alpha", "1", "--no-plots", "--quiet"]) == 0
    cfg = json.loads((tmp_path / "Q.log.json").read_text())["config"]
    assert cfg["starts"] == "random" and cfg["rewards"]["wall"] == -3
    q = np.load(out)
    grid = parse_map(grid_file.read_text(), random_starts=True)
    res = train(grid, TrainConfig(episodes=2000, alpha=1.0, starts="random", seed=0,
                                  rewards=Rewards(step=-1, obstacle=-20, goal=100, wall=-3)))
    assert np.array_equal(q, res.q)  # the table the CLI writes is the trainer's
    for a, b in grid.free_cells():  # the greedy rollout from every free cell reaches the goal
        assert run(grid.with_start((a, b)), q, 1, 16)[0].last_tile == Tile.E, (a, b)
