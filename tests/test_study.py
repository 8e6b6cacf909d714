"""Studies (docs/spec.md section 12, ``qaccel study``): the convergence measures on a hand-worked 1x2
corridor and against a recomputation written here (one learn run per checkpoint, a breadth-first
search and a greedy walk of our own); ``study alpha`` on a small walled room (more episodes at a
smaller alpha), the same on the executor and in a plain loop; the amaranth backend against the model;
``obstacles`` and ``transfer``; the exit codes of bad input."""

import json
from collections import deque
from dataclasses import replace

import numpy as np
import pytest

import qaccel.runs.study as study_runs
from qaccel.cli import main
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, parse_map, random_map
from qaccel.rewards import Rewards
from qaccel.tiles import Tile
from sw.convergence import convergence, tables_at
from sw.lagged import learn_lagged
from sw.learn import learn

from conftest import status, serial

ROOM = "STTWTT\nTWTWTT\nTWTTTT\nTWWWTW\nTTTTTE\n"
DELTAS = ((0, -1), (0, 1), (-1, 0), (1, 0))   # left, right, up, down (docs/spec.md section 3)


def run_json(argv, capsys):
    assert main(argv + ["--json", "--quiet"]) == 0
    return json.loads(capsys.readouterr().out)


# -- the measures -------------------------------------------------------------------------------------

def test_corridor_by_hand():
    """1x2 "SE", epsilon 0, alpha ~1, step reward -1: episode 0 bumps left (Q[S][left] = -1), then goes
    right onto E (Q[S][right] = 1 - 2^-F): the policy is optimal from checkpoint 1; episodes 1 and 2
    change nothing, so the values converge at checkpoint 2."""
    grid = parse_map("SE\n", "se")
    cfg = LearnConfig.make(3, 10, alpha=1.0, gamma=1.0, epsilon_start=0.0, epsilon_min=0.0,
                           rewards=Rewards(step=-1.0, obstacle=0.0, goal=1.0))
    c = convergence(grid, cfg, 1, optimal=1.0, q_tol=0.01)
    one = 2 ** cfg.q_frac
    assert c.episodes_at == (0, 1, 2, 3)
    assert c.optimal_fraction == (0.0, 1.0, 1.0, 1.0)
    assert list(c.final[0]) == [-one, one - 1, 0, 0]
    assert c.q_change == (1.0, 0.0, 0.0)
    assert (c.policy, c.value) == (1, 2)
    # A tolerance above the first change: converged at checkpoint 1; an unreachable fraction: none.
    assert convergence(grid, cfg, 1, q_tol=1.5).value == 1
    assert convergence(grid, replace(cfg, episodes=1), 1, optimal=1.0).policy == 1


def _bfs(tiles):
    """Steps from every cell to the nearest E over the four moves (None: unreachable)."""
    rows, cols = tiles.shape
    dist = {(int(a), int(b)): 0 for a, b in zip(*np.nonzero(tiles == Tile.E))}
    todo = deque(dist)
    while todo:
        a, b = todo.popleft()
        for da, db in DELTAS:
            p = (a - da, b - db)
            if 0 <= p[0] < rows and 0 <= p[1] < cols and tiles[p] in (Tile.S, Tile.T) and p not in dist:
                dist[p] = dist[(a, b)] + 1
                todo.append(p)
    return dist


def _greedy_length(tiles, q, start):
    """Steps of the greedy walk (np.argmax: the lowest code on a tie) to E, None if it fails."""
    rows, cols = tiles.shape
    cell, seen = start, {start}
    for steps in range(1, rows * cols + 1):
        da, db = DELTAS[int(np.argmax(q[cell[0] * cols + cell[1]]))]
        nxt = (cell[0] + da, cell[1] + db)
        if not (0 <= nxt[0] < rows and 0 <= nxt[1] < cols) or tiles[nxt] == Tile.W:
            nxt = cell
        if tiles[nxt] == Tile.E:
            return steps
        if tiles[nxt] == Tile.O or nxt in seen:
            return None
        seen.add(nxt)
        cell = nxt
    return None


def _fraction(tiles, q):
    dist = _bfs(tiles)
    starts = [c for c in dist if tiles[c] != Tile.E]
    return sum(_greedy_length(tiles, q, c) == dist[c] for c in starts) / len(starts)


def _first_from(ok, at):
    for i in range(len(ok)):
        if all(ok[i:]):
            return at[i]
    return None


@pytest.mark.parametrize("alpha,seed", [(0.5, 1), (0.9, 3)])
def test_against_recomputation(alpha, seed):
    """Every checkpoint's table is the final table of a run cut to k*K episodes; the fractions, the
    changes and both convergence episodes equal ours."""
    grid = parse_map(ROOM, "room", random_starts=True)
    cfg = LearnConfig.make(120, None, alpha=alpha, grid=grid, starts="random", seed=seed, epsilon_decay=0.98)
    c = convergence(grid, cfg, 20, optimal=0.9, q_tol=0.05)
    at = [0, 20, 40, 60, 80, 100, 120]
    tables = [np.zeros((grid.n_states, 4), dtype=np.int64)] + [learn(grid, replace(cfg, episodes=k)).q
                                                               for k in at[1:]]
    for mine, theirs in zip(tables, tables_at(grid, cfg, 20)):
        assert np.array_equal(mine, theirs)
    fractions = [_fraction(grid.tiles, q) for q in tables]
    assert list(c.optimal_fraction) == pytest.approx(fractions)
    changes = [np.abs(b - a).max() / 2 ** cfg.q_frac for a, b in zip(tables, tables[1:])]
    assert list(c.q_change) == pytest.approx(changes)
    assert c.policy == _first_from([f >= 0.9 for f in fractions], at)
    assert c.value == _first_from([d < 0.05 for d in changes], at[1:])
    assert c.policy is not None   # the case is not vacuous


# -- the command --------------------------------------------------------------------------------------

ALPHA_ARGS = ["study", "alpha", "--values", "0.1,0.9", "--seeds", "4", "--episodes", "200", "--every", "10",
              "--optimal", "0.8", "--epsilon-decay", "0.99"]


def test_alpha_study_shape_and_executor(tmp_path, capsys, monkeypatch):
    """On the room map (thesis rewards, exploring starts) alpha 0.1 needs more episodes than 0.9 (measured:
    policy 20 in all four seeds at 0.1, 10 at 0.9); the Dask executor and a plain loop agree; the
    files are written."""
    room = tmp_path / "room.txt"
    room.write_text(ROOM)
    out = tmp_path / "out"
    argv = ALPHA_ARGS + ["--map", str(room), "-o", str(out)]
    dask = run_json(argv, capsys)
    lo, hi = dask["points"]
    assert (lo["x"], hi["x"]) == (0.1, 0.9)
    assert lo["policy"]["reached"] == hi["policy"]["reached"] == 4
    assert lo["policy"]["mean"] > hi["policy"]["mean"]
    assert [r["seed"] for r in lo["runs"]] == [1, 2, 3, 4]
    assert dask["checkpoints"] == list(range(0, 201, 10))
    assert json.loads((out / "study.json").read_text()) == dask
    assert "| alpha 0.1 |" in (out / "report.md").read_text()
    assert (out / "study.png").read_bytes()[:4] == b"\x89PNG"
    monkeypatch.setattr(study_runs, "run_tasks", serial)
    assert run_json(argv, capsys) == dask


def test_amaranth_equals_model(tmp_path, capsys, monkeypatch):
    """A tiny study on the amaranth learner (one run per checkpoint) gives the model's JSON."""
    monkeypatch.setattr(study_runs, "run_tasks", serial)
    room = tmp_path / "tiny.txt"
    room.write_text("STT\nTWE\n")
    argv = ["study", "alpha", "--map", str(room), "--values", "0.3,0.9", "--seeds", "1", "--episodes", "12",
            "--every", "4", "--max-steps", "12", "-o", str(tmp_path / "o")]
    model = run_json(argv, capsys)
    hw = run_json(argv + ["--backend", "amaranth"], capsys)
    assert hw.pop("backend") == "amaranth" and model.pop("backend") == "model"
    assert hw == model
    assert any(r["policy"] is not None for p in model["points"] for r in p["runs"])


def test_obstacles_and_transfer(tmp_path, capsys, monkeypatch):
    """``obstacles``: each run's map is random_map's of its seed, x the mean walls; ``transfer``: from
    zero is the plain run on the second map, the other starts from the first map's final table."""
    monkeypatch.setattr(study_runs, "run_tasks", serial)
    obs = run_json(["study", "obstacles", "--size", "5", "--densities", "0,0.3", "--seeds", "2",
                    "--episodes", "40", "--every", "20", "-o", str(tmp_path / "a")], capsys)
    assert [p["density"] for p in obs["points"]] == [0.0, 0.3]
    for p in obs["points"]:
        for r in p["runs"]:
            g = random_map(5, 5, np.random.default_rng(r["seed"]), p["density"], obstacle=Tile.W)
            assert r["map"] == g.letters() and r["walls"] == int(np.sum(g.tiles == Tile.W))
        assert p["x"] == sum(r["walls"] for r in p["runs"]) / 2
    assert obs["points"][0]["x"] == 0 and obs["points"][1]["x"] > 0

    room = tmp_path / "room.txt"
    room.write_text(ROOM)
    tr = run_json(["study", "transfer", "--map", str(room), "--move-goal", "0,5", "--seeds", "1",
                   "--episodes", "60", "--every", "20", "-o", str(tmp_path / "b")], capsys)
    grid = parse_map(ROOM, "room", random_starts=True)
    target = study_runs.moved_goal(grid, (0, 5))
    cfg = LearnConfig.make(60, None, grid=grid, starts="random", seed=1)
    source = convergence(grid, cfg, 20)
    zero, moved = (p["runs"][0] for p in tr["points"])
    assert tr["source"]["runs"][0]["policy"] == source.policy
    assert {k: zero[k] for k in ("policy", "value")} == {"policy": convergence(target, cfg, 20).policy,
                                                          "value": convergence(target, cfg, 20).value}
    assert moved["optimal_fraction"] == list(convergence(target, cfg, 20, q_init=source.final).optimal_fraction)


@pytest.mark.parametrize("extra", [
    ["alpha", "--values", ""], ["alpha", "--values", "0.5,0.1"], ["alpha", "--values", "0,0.5"],
    ["alpha", "--values", "0.5,1.5"], ["gamma", "--values", "0.5,1.1"], ["alpha", "--values", "x"],
    ["alpha", "--values", "0.5", "--seeds", "0"], ["alpha", "--values", "0.5", "--every", "7"],
    ["alpha", "--values", "0.5", "--optimal", "2"], ["transfer", "--move-goal", "1,1"],
    ["transfer", "--to", "thesis4x4"], ["alpha", "--values", "0.5", "--alpha", "0.2"],
])
def test_bad_input(extra, tmp_path, capsys):
    """Exit 2 naming the flag, before any run (the room map: (1, 1) is a wall)."""
    room = tmp_path / "room.txt"
    room.write_text(ROOM)
    argv = ["study", extra[0], "--map", str(room), "--episodes", "20", "--every", "10"] + extra[1:]
    assert status(argv + ["-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    flag = [a for a in extra if a.startswith("--")][-1]
    assert flag in err


def test_bad_density_and_scheduler(tmp_path, capsys):
    """A density outside [0, 1), not increasing densities, an unreachable scheduler: exit 2 naming the flag."""
    base = ["study", "obstacles", "--size", "8", "--episodes", "20", "--every", "10", "-o", str(tmp_path)]
    for d in ("0,1.0", "0.2,0.1", "-0.1"):
        assert status(base + ["--densities", d]) == 2
        assert "--densities" in capsys.readouterr().err
    assert status(base + ["--densities", "0", "--seeds", "1", "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "--scheduler" in capsys.readouterr().err


class _Counting:
    def __init__(self, rng):
        self.rng, self.draws = rng, 0

    def random(self, *a, **k):
        self.draws += 1
        return self.rng.random(*a, **k)

    def permutation(self, *a, **k):
        return self.rng.permutation(*a, **k)


def test_wall_map_cap():
    """wall_map is random_map's map when it needs at most ``attempts`` draws, else exit 2 naming
    --densities (random_map alone would go on drawing)."""
    seed = next(s for s in range(1, 200) if _draws(s) >= 3)
    n = _draws(seed)
    want = random_map(8, 8, np.random.default_rng(seed), 0.8, obstacle=Tile.W)
    assert np.array_equal(study_runs.wall_map(8, 0.8, seed, attempts=n).tiles, want.tiles)
    with pytest.raises(study_runs.UserError, match="--densities 0.8"):
        study_runs.wall_map(8, 0.8, seed, attempts=n - 1)


def _draws(seed):
    rng = _Counting(np.random.default_rng(seed))
    random_map(8, 8, rng, 0.8, obstacle=Tile.W)
    return rng.draws


def test_checkpoint_tables_of_a_lagged_run():
    """With a lag (docs/spec.md 9.8) the checkpoints are the lagged model's runs cut to k*K episodes
    (not the exact model's: the two differ on this run)."""
    grid = load_map("thesis4x4")
    cfg = replace(LearnConfig.make(200, 100, slippery=True, seed=2), lag=3)
    want = [learn_lagged(grid, replace(cfg, episodes=k), lag=3).q for k in (50, 100, 150, 200)]
    got = tables_at(grid, cfg, 50)[1:]
    assert all(np.array_equal(a, b) for a, b in zip(got, want))
    assert not np.array_equal(want[-1], learn(grid, replace(cfg, lag=0)).q)
