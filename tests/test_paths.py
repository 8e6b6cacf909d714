"""Greedy paths from every cell (docs/spec.md section 11.4, ``qaccel paths``): hand-worked maps and tables
(corridors, a dead end, a goal behind a wall, a loop, a blocked move, a 1x2 map, names beyond Z), the
warehouse map with a learned table against a breadth-first search and a greedy walk written here, the
model's episodes against its paths, the command's text, JSON and exit codes, a backend that disagrees,
the flow's step, and the amaranth backend."""

import json
from collections import deque

import numpy as np
import pytest

from conftest import random_q
from qaccel.backends.base import FEATURES, Backend
from qaccel.backends.model import ModelBackend
from qaccel.backends.registry import BACKENDS
from qaccel.cli import main
from qaccel.flow.run import STEPS
from qaccel.flow.steps import FlowTable, run_steps
from qaccel.learnconfig import LearnConfig
from qaccel.maps import MapOptions, load_map, parse_map
from qaccel.pack import pack
from qaccel.record import Record
from qaccel.report.flow import FlowReport
from qaccel.report.metrics import METRICS
from qaccel.report.paths import paths_markdown
from qaccel.runconfig import RunConfig
from qaccel.runs.paths import first_path_difference, paths_job
from qaccel.tiles import Tile
from sw.learn import learn
from sw.paths import episode, greedy_path, path_of_episode, plan

L, R, U, D = 0, 1, 2, 3   # docs/spec.md section 3: left, right, up, down
DELTAS4 = {L: (0, -1), R: (0, 1), U: (-1, 0), D: (1, 0)}


def status(argv):
    """``qaccel ARGV``'s exit status (argparse's own errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def name(a, b):
    """A cell name written out here: rows A.., AA.. as a spreadsheet's columns, columns from 1."""
    letters, n = "", a + 1
    while n:
        n, r = divmod(n - 1, 26)
        letters = chr(65 + r) + letters
    return f"{letters}{b + 1}"


def table(grid, actions, default=L, n_actions=4):
    """A Q-table whose greedy action is ``actions[cell name]`` (``default`` elsewhere)."""
    q = np.zeros((grid.n_states, n_actions))
    for a in range(grid.rows):
        for b in range(grid.cols):
            q[grid.state(a, b), actions.get(name(a, b), default)] = 1.0
    return q


def by_cell(result):
    return {s["cell"]: s for s in result.as_json()["starts"]}


def starts_of(grid, q, max_steps=None):
    return by_cell(paths_job("model", grid, q, max_steps))


# ---------------------------------------------------------------- hand-worked maps

def test_a_corridor_goes_right_to_the_goal():
    grid = parse_map("STTE", "corridor")
    got = starts_of(grid, table(grid, {}, default=R))
    assert got == {
        "A1": {"cell": "A1", "row": 0, "col": 0, "path": ["A1", "A2", "A3", "A4"], "length": 3, "shortest": 3,
               "optimal": True},
        "A2": {"cell": "A2", "row": 0, "col": 1, "path": ["A2", "A3", "A4"], "length": 2, "shortest": 2,
               "optimal": True},
        "A3": {"cell": "A3", "row": 0, "col": 2, "path": ["A3", "A4"], "length": 1, "shortest": 1, "optimal": True}}


def test_s_e_w_one_step_and_the_bump_at_the_edge():
    grid = parse_map("SEW", "sew")
    assert starts_of(grid, table(grid, {"A1": R}))["A1"]["path"] == ["A1", "A2"]
    left = paths_job("model", grid, table(grid, {"A1": L}))   # off the grid: blocked, a loop where it stands
    assert left.as_json()["starts"] == [{"cell": "A1", "row": 0, "col": 0, "path": ["A1", "A1"], "length": None,
                                         "shortest": 1, "optimal": False}]
    assert left.plan.optimal_fraction == 0.0 and left.plan.starts[0].path.outcome == "loop"


def test_a_blocked_move_into_a_wall_is_a_loop_at_the_start():
    grid = parse_map("SWT\nTTE", "wall")
    start = starts_of(grid, table(grid, {"A1": R, "B1": R, "B2": R, "A3": D}))
    assert start["A1"]["path"] == ["A1", "A1"] and start["A1"]["length"] is None and start["A1"]["shortest"] == 3
    assert start["B1"] == {"cell": "B1", "row": 1, "col": 0, "path": ["B1", "B2", "B3"], "length": 2,
                           "shortest": 2, "optimal": True}
    assert start["A3"]["path"] == ["A3", "B3"] and start["A3"]["optimal"]
    assert greedy_path(grid, table(grid, {"A1": R}), (0, 0), 6).why() == "a loop at A1"


def test_a_dead_end():
    # S T T      down from A1 into the dead end C1 (walls right, the edge below): a loop at C1
    # T W E
    # T W W
    grid = parse_map("STT\nTWE\nTWW", "dead end")
    got = starts_of(grid, table(grid, {}, default=D))
    assert got["A1"]["path"] == ["A1", "B1", "C1", "C1"] and got["A1"]["length"] is None
    assert [got[c]["shortest"] for c in ("A1", "A2", "A3", "B1", "C1")] == [3, 2, 1, 4, 5]
    assert got["A2"]["path"] == ["A2", "A2"]                 # down into the wall B2
    assert got["A3"]["path"] == ["A3", "B3"] and got["A3"]["optimal"]
    assert paths_job("model", grid, table(grid, {}, default=D)).plan.optimal_fraction == 1 / 5


def test_a_goal_behind_a_wall_is_reached_round_it():
    grid = parse_map("SWE\nTTT", "behind")
    got = starts_of(grid, table(grid, {"A1": D, "B1": R, "B2": R, "B3": U}))
    assert got["A1"] == {"cell": "A1", "row": 0, "col": 0, "path": ["A1", "B1", "B2", "B3", "A3"], "length": 4,
                         "shortest": 4, "optimal": True}
    straight = starts_of(grid, table(grid, {"A1": R, "B1": R, "B2": R, "B3": U}))
    assert straight["A1"]["path"] == ["A1", "A1"] and not straight["A1"]["optimal"]


def test_a_table_bouncing_between_two_cells_loops():
    grid = parse_map("STTE", "bounce")
    got = starts_of(grid, table(grid, {"A1": R, "A2": L, "A3": R}))
    assert got["A1"]["path"] == ["A1", "A2", "A1"] and got["A2"]["path"] == ["A2", "A1", "A2"]
    assert got["A1"]["length"] is None and got["A3"]["length"] == 1
    p = greedy_path(grid, table(grid, {"A1": R, "A2": L}), (0, 0), 16)
    assert p.outcome == "loop" and p.why() == "a loop at A1"


def test_an_obstacle_and_the_step_limit():
    grid = parse_map("STTTE\nTOTTT", "limit")
    q = table(grid, {"B1": R, "A1": R, "A2": R, "A3": R, "A4": R})
    got = starts_of(grid, q, max_steps=3)
    assert got["B1"]["path"] == ["B1", "B2"] and got["B1"]["length"] is None    # the obstacle is listed
    assert got["A1"]["path"] == ["A1", "A2", "A3", "A4"] and got["A1"]["length"] is None   # 3 steps, no E
    assert got["A2"]["length"] == 3 and got["A2"]["optimal"]                  # E exactly at the limit: reached
    assert greedy_path(grid, q, (0, 0), 3).why() == "the step limit, 3 steps"
    assert greedy_path(grid, q, (1, 0), 3).why() == "an obstacle at B2"


def test_a_one_by_two_map():
    grid = parse_map("SE", "1x2")
    assert starts_of(grid, table(grid, {"A1": R}))["A1"]["path"] == ["A1", "A2"]
    assert starts_of(grid, table(grid, {"A1": U}))["A1"]["path"] == ["A1", "A1"]


def test_cell_names_beyond_z():
    grid = parse_map("\n".join(["S"] + ["T"] * 26 + ["E"]), "tall")     # 28 rows: A .. Z, AA, AB
    got = starts_of(grid, table(grid, {}, default=D))
    assert got["A1"]["path"] == [name(a, 0) for a in range(28)] and got["A1"]["length"] == 27
    assert got["A1"]["path"][-3:] == ["Z1", "AA1", "AB1"]
    assert got["AA1"] == {"cell": "AA1", "row": 26, "col": 0, "path": ["AA1", "AB1"], "length": 1, "shortest": 1,
                          "optimal": True}


def test_no_reachable_goal_is_refused(tmp_path, capsys):
    grid = parse_map("STO\nOOE", "sealed")
    result = paths_job("model", grid, table(grid, {}, default=R), require_goal=False)
    assert result.plan.optimal_fraction is None and all(s["shortest"] is None for s in result.as_json()["starts"])
    m = tmp_path / "sealed.txt"
    m.write_text("STO\nOOE\n")
    np.save(tmp_path / "q.npy", table(grid, {}, default=R))
    assert main(["paths", "--map", str(m), "--qtable", str(tmp_path / "q.npy")]) == 2
    err = capsys.readouterr().err
    assert "no free cell can reach a goal" in err and str(m) in err and "Traceback" not in err


# ---------------------------------------------------------------- a learned table, checked independently

def bfs(letters, moves):
    """Steps from every cell to the nearest E, written here: None where none is reachable."""
    rows, cols = len(letters), len(letters[0])
    dist = {(a, b): 0 for a in range(rows) for b in range(cols) if letters[a][b] == "E"}
    todo = deque(dist)
    while todo:
        a, b = todo.popleft()
        for da, db in moves:
            p = (a - da, b - db)
            if 0 <= p[0] < rows and 0 <= p[1] < cols and letters[p[0]][p[1]] in "ST" and p not in dist:
                dist[p] = dist[(a, b)] + 1
                todo.append(p)
    return dist


def walk(letters, q, start, limit):
    """The steps of the greedy path to E, written here, or None when it fails."""
    rows, cols = len(letters), len(letters[0])
    cell, seen = start, {start}
    for step in range(1, limit + 1):
        da, db = DELTAS4[int(np.argmax(q[cell[0] * cols + cell[1]]))]
        t = (cell[0] + da, cell[1] + db)
        if 0 <= t[0] < rows and 0 <= t[1] < cols and letters[t[0]][t[1]] != "W":
            cell = t
        if letters[cell[0]][cell[1]] == "E":
            return step
        if letters[cell[0]][cell[1]] == "O" or cell in seen:
            return None
        seen.add(cell)
    return None


def test_warehouse_learned_table_optimal_fraction_equals_a_bfs_written_here():
    grid = load_map("warehouse8x8")
    q = learn(grid, LearnConfig.make(600, grid=grid, rewards="warehouse")).q
    letters = grid.letters()
    dist = bfs(letters, DELTAS4.values())
    free = [(a, b) for a in range(8) for b in range(8) if letters[a][b] in "ST"]
    steps = {c: walk(letters, q, c, 64) for c in free}
    want = sum(steps[c] is not None and steps[c] == dist[c] for c in free) / sum(c in dist for c in free)
    result = paths_job("model", grid, q)
    assert result.plan.optimal_fraction == pytest.approx(want)
    assert 0 < want < 1                                  # a table with optimal and other starts
    for s in result.as_json()["starts"]:
        c = (s["row"], s["col"])
        assert s["length"] == steps[c] and s["shortest"] == dist.get(c)


# ---------------------------------------------------------------- the model's episodes and its paths

@pytest.mark.parametrize("seed", range(6))
def test_episodes_cut_at_their_loop_are_the_paths(seed):
    """What a backend's paths kind gives (one episode per start, to the step limit through a loop), cut at
    the first loop, is the section 11.4 path; the model backend gives the same on the table and on its image."""
    text = ["STTWT", "TWTOT", "TTTWE", "WTTTT"]
    grid = parse_map("\n".join(text), "mixed")
    q = random_q(grid, 4 if seed % 2 else 8, seed)
    limit = 12
    starts = grid.free_cells()
    run = RunConfig.make(1, limit)
    eps = ModelBackend().paths(grid, None, run, starts, q=q)
    assert eps == ModelBackend().paths(grid, pack(grid, q), run, starts)       # the packed policy words
    for start, (record, cells) in zip(starts, eps):
        p = greedy_path(grid, q, start, limit)
        assert path_of_episode(grid, start, cells, limit) == p
        assert (record, cells) == episode(grid, q, start, limit)
        assert record.steps == len(cells) and record.episode == 0
        if p.outcome == "loop":                               # the episode runs on to the step limit
            assert record.steps == limit and record.last_tile in (Tile.S, Tile.T)
        else:
            assert list(p.cells[1:]) == cells and record.steps == p.steps
            assert record.reward == (p.outcome == "reached")
    assert [s.path for s in plan(grid, q, limit).starts] == [greedy_path(grid, q, s, limit) for s in starts]


# ---------------------------------------------------------------- the command

@pytest.fixture
def wall_map(tmp_path):
    """A small map with walls, and a table that takes the one way round them."""
    m = tmp_path / "walls.txt"
    m.write_text("STT\nWWT\nETT\n")
    grid = load_map(str(m))
    q = table(grid, {"A1": R, "A2": R, "A3": D, "B3": D, "C3": L, "C2": L})
    np.save(tmp_path / "q.npy", q)
    return str(m), str(tmp_path / "q.npy"), grid, q


def test_text_output(wall_map, capsys):
    m, qf, _, _ = wall_map
    assert main(["paths", "--map", m, "--qtable", qf]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "A1: A1 -> A2 -> A3 -> B3 -> C3 -> C2 -> C1  length 6, shortest 6"
    assert lines[4] == "C2: C2 -> C1  length 1, shortest 1"
    assert len(lines) == 7 and lines[-1].startswith("optimal fraction 1.0000: 6 of the 6 starts")


def test_text_output_of_failing_and_longer_paths(tmp_path, capsys):
    m = tmp_path / "m.txt"
    m.write_text("STT\nTTT\nTTE\n")
    grid = load_map(str(m))
    # A1 down, B1 right, B2 up, A2 right, A3 down, B3 down: 6 steps where 4 would do; C1 into the edge
    q = table(grid, {"A1": D, "B1": R, "B2": U, "A2": R, "A3": D, "B3": D, "C2": R, "C1": L})
    np.save(tmp_path / "q.npy", q)
    assert main(["paths", "--map", str(m), "--qtable", str(tmp_path / "q.npy"), "--max-steps", "9"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "A1: A1 -> B1 -> B2 -> A2 -> A3 -> B3 -> C3  length 6 (not optimal), shortest 4"
    assert "C1: C1 -> C1  fails (a loop at C1), shortest 2" in lines
    assert lines[-1] == ("optimal fraction 0.5000: 4 of the 8 starts that can reach E take a shortest path; "
                         "1 of 8 paths fail")


def test_json_schema(wall_map, capsys):
    m, qf, grid, q = wall_map
    assert main(["paths", "--map", m, "--qtable", qf, "--json", "--actions", "4"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"starts", "optimal_fraction", "backend"} and out["backend"] == "model"
    assert isinstance(out["optimal_fraction"], float) and out["optimal_fraction"] == 1.0
    assert [(s["row"], s["col"]) for s in out["starts"]] == grid.free_cells()
    for s in out["starts"]:
        assert list(s) == ["cell", "row", "col", "path", "length", "shortest", "optimal"]
        assert s["cell"] == name(s["row"], s["col"]) == s["path"][0]
        assert all(isinstance(c, str) for c in s["path"])
        assert s["length"] is None or isinstance(s["length"], int)
        assert s["shortest"] is None or isinstance(s["shortest"], int)
        assert isinstance(s["optimal"], bool) and s["optimal"] == (s["length"] == s["shortest"] is not None)
        assert s["length"] is None or s["length"] == len(s["path"]) - 1


def test_a_map_needs_no_start(tmp_path, capsys):
    m = tmp_path / "nostart.txt"
    m.write_text("TTE\n")
    grid = load_map(str(m), opts=MapOptions(random_starts=True))
    np.save(tmp_path / "q.npy", table(grid, {}, default=R))
    assert main(["paths", "--map", str(m), "--qtable", str(tmp_path / "q.npy"), "--json"]) == 0
    assert [s["path"] for s in json.loads(capsys.readouterr().out)["starts"]] == [["A1", "A2", "A3"], ["A2", "A3"]]


def test_quiet_prints_nothing(wall_map, capsys):
    m, qf, _, _ = wall_map
    assert main(["paths", "--map", m, "--qtable", qf, "--quiet"]) == 0
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("extra, needle", [
    (["--actions", "8"], "--actions 8: the Q-table"),
    (["--max-steps", "0"], "--max-steps"),
    (["--max-steps", str(2 ** 32)], "--max-steps"),
    (["--backend", "nosuch"], "--backend"),
    (["--actions", "5"], "--actions"),
])
def test_bad_input_exits_2(wall_map, capsys, extra, needle):
    m, qf, _, _ = wall_map
    assert status(["paths", "--map", m, "--qtable", qf] + extra) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_a_table_of_the_wrong_shape_exits_2(wall_map, tmp_path, capsys):
    m, _, _, _ = wall_map
    np.save(tmp_path / "bad.npy", np.zeros((4, 4)))
    assert main(["paths", "--map", m, "--qtable", str(tmp_path / "bad.npy")]) == 2
    err = capsys.readouterr().err
    assert "shape (4, 4)" in err and "(9, 4)" in err
    assert status(["paths", "--map", m]) == 2                # --qtable is required
    assert "--qtable" in capsys.readouterr().err


# ---------------------------------------------------------------- a backend that disagrees

class Corrupt(Backend):
    """A hardware backend that gives the model's episodes, one of them changed by ``change``."""

    name = "corrupt"
    features = {"paths": frozenset(FEATURES)}

    def __init__(self, change, start):
        self.change, self.start, self.calls = change, start, []

    def paths(self, grid, image, run, starts, **options):
        self.calls.append((image, run))
        out = ModelBackend().paths(grid, image, run, starts)
        k = starts.index(self.start)
        out[k] = self.change(*out[k])
        return out


def test_a_differing_record_or_cell_names_the_first_differing_start(wall_map, monkeypatch, capsys):
    m, qf, grid, q = wall_map
    one_more = Corrupt(lambda rec, cells: (Record.of(0, rec.last_tile, rec.steps + 1), cells), (1, 2))
    monkeypatch.setitem(BACKENDS, "corrupt", one_more)
    result = paths_job("corrupt", grid, q)
    assert result.checked and result.difference.startswith("start B3: backend gave {")
    image, run = one_more.calls[0]
    assert image.meta["tile_bits"] == 3 and run.episodes == 1 and run.max_steps == 9 and run.epsilon == 0
    assert main(["paths", "--map", m, "--qtable", qf, "--backend", "corrupt", "--json"]) == 1
    cap = capsys.readouterr()
    assert "MISMATCH" in cap.err and "start B3" in cap.err and json.loads(cap.out)["backend"] == "corrupt"
    detour = Corrupt(lambda rec, cells: (rec, cells[:1] + [(0, 0)] + cells[2:]), (0, 0))
    monkeypatch.setitem(BACKENDS, "corrupt", detour)
    assert paths_job("corrupt", grid, q).difference == "start A1, step 2: backend landed on A1, model on A3"
    untraced = Corrupt(lambda rec, cells: (rec, None), (0, 0))      # no trace: the record alone is checked
    monkeypatch.setitem(BACKENDS, "corrupt", untraced)
    assert paths_job("corrupt", grid, q).difference is None


def test_first_path_difference_counts_the_paths():
    rec = Record.of(0, Tile.E, 1)
    assert first_path_difference([(0, 0)], [], [(rec, [(0, 1)])]) == \
        "backend gave 0 paths, model gives 1 (one per free cell)"
    assert first_path_difference([(0, 0)], [(rec, [(0, 1), (0, 2)])], [(rec, [(0, 1)])]) == \
        "start A1: backend traced 2 steps, model takes 1"


# ---------------------------------------------------------------- the flow's step and report section

def test_the_flow_step_writes_the_json_the_picture_and_the_section(wall_map, tmp_path, capsys):
    m, qf, grid, q = wall_map
    step = next(s for s in STEPS if s.name == "paths")
    assert "paths" in next(s for s in STEPS if s.name == "report").reads and "paths" in FlowReport.__dataclass_fields__
    state = {"grid": grid, "qtable": FlowTable(q, None), "outdir": tmp_path}
    metrics = run_steps([step], state)["paths"]
    assert main(["paths", "--map", m, "--qtable", qf, "--json"]) == 0
    assert json.loads((tmp_path / "paths.json").read_text()) == json.loads(capsys.readouterr().out)
    assert (tmp_path / "paths.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert metrics == {"qaccel__paths__optimal_fraction": 1.0, "qaccel__paths__starts": 6,
                       "qaccel__paths__reachable": 6, "qaccel__paths__failed": 0}
    assert set(metrics) <= set(METRICS)
    md = "\n".join(paths_markdown(state["paths"]))
    assert md.startswith("## Path planning") and "**Optimal fraction 1.0000**: 6 of the 6 starts" in md
    assert "![greedy paths](paths.png)" in md and "Failing starts" not in md


def test_the_flow_section_names_the_failing_starts(tmp_path):
    grid = parse_map("STTE", "bounce")
    state = {"grid": grid, "qtable": FlowTable(table(grid, {"A1": R, "A2": L, "A3": R}), None), "outdir": tmp_path}
    metrics = run_steps([next(s for s in STEPS if s.name == "paths")], state)["paths"]
    assert metrics["qaccel__paths__failed"] == 2 and metrics["qaccel__paths__optimal_fraction"] == 1 / 3
    p = state["paths"]
    assert p.failing == ["A1", "A2"] and p.longer == [] and p.max_steps == 4
    assert "Failing starts: A1, A2." in paths_markdown(p)


# ---------------------------------------------------------------- hardware

def test_amaranth_paths_equal_the_models(wall_map, capsys):
    """Needs the amaranth backend's paths kind (docs/spec.md section 11.4): every start of a wall map in
    one simulation, equal to the model."""
    m, qf, _, _ = wall_map
    assert main(["paths", "--map", m, "--qtable", qf, "--json"]) == 0
    want = json.loads(capsys.readouterr().out)
    assert status(["paths", "--map", m, "--qtable", qf, "--json", "--backend", "amaranth"]) == 0
    cap = capsys.readouterr()
    got = json.loads(cap.out)
    assert got["backend"] == "amaranth" and "MISMATCH" not in cap.err
    assert got["starts"] == want["starts"] and got["optimal_fraction"] == want["optimal_fraction"]
