"""Episode paths, visits and inference waveforms drawn from the accelerator's trace and VCD
(qaccel.pictures.episodes, .hardware): every drawn value is compared with an independent run of the
reference model (sw.model) and with the docs/spec.md section 8.2 cycle count."""

from types import SimpleNamespace

import numpy as np
import pytest

from qaccel.maps import load_map, parse_map
from qaccel.pictures.episodes import episode_path, pick_episodes, visit_counts
from qaccel.pictures.hardware import inference_pictures
from qaccel.runconfig import RunConfig
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions

PNG = b"\x89PNG\r\n\x1a\n"
RUN = RunConfig.make(60, 100, seed=2022, slippery=True)


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    from qaccel.qtable import from_gymnasium
    from qaccel.thesis import FIG_3_9_GYM
    grid = load_map("thesis4x4")
    q = from_gymnasium(FIG_3_9_GYM)
    out = tmp_path_factory.mktemp("pictures")
    pics = inference_pictures(grid, q, RUN, out, "fig39", "thesis Fig 3.9 table")
    trace = []
    records = model_run(grid, q, RUN.episodes, RUN.max_steps, RUN.epsilon, RUN.seed, RUN.slippery, trace=trace)
    return SimpleNamespace(grid=grid, pics=pics, out=out, trace=trace, records=records)


def test_the_two_episodes_are_the_models(drawn):
    p = drawn.pics
    assert p.equal_to_model and p.difference is None
    slipped = {t.episode for t in drawn.trace if t.chosen != t.action}
    for kind in ("O", "E"):
        ends = [r for r in drawn.records[:p.pick_within] if r.last_tile == Tile[kind] and r.episode in slipped]
        want = min(ends, key=lambda r: (r.steps, r.episode))
        e = p.paths[kind]
        assert (e.episode, e.steps, e.last_tile) == (want.episode, want.steps, kind)
        steps = [t for t in drawn.trace if t.episode == want.episode]
        assert e.positions == [tuple(drawn.grid.start)] + [(t.a, t.b) for t in steps]
        assert e.chosen == [t.chosen for t in steps] and e.executed == [t.action for t in steps]
        assert e.slips == [t.step for t in steps if t.chosen != t.action] and e.slips
        before = e.positions[:-1]
        assert e.bumps == [t.step for t, at in zip(steps, before) if (t.a, t.b) == at]
        assert (drawn.out / f"fig39.path_{'obstacle' if kind == 'O' else 'goal'}.png").read_bytes()[:8] == PNG


def test_visits_count_the_models_positions(drawn):
    counts = np.zeros((4, 4), dtype=int)
    counts[0, 0] = RUN.episodes                  # every episode starts there
    for t in drawn.trace:
        counts[t.a, t.b] += 1
    v = drawn.pics.visits
    assert v.counts == counts.tolist() and v.steps == len(drawn.trace) == sum(r.steps for r in drawn.records)
    assert v.counts[3][3] == sum(r.last_tile == Tile.E for r in drawn.records)   # the goal: once per success


def test_waveforms_show_the_models_steps_at_their_cycles(drawn):
    """The last step of episode e is in cycle sum(steps of episodes 0..e) (the first step is in
    cycle 1, one step per cycle: docs/spec.md section 8.2), and the drawn rows hold the model's values."""
    p = drawn.pics
    assert (drawn.out / "fig39.vcd").stat().st_size > 0
    for kind, w in p.waves.items():
        e = p.paths[kind].episode
        rec = drawn.records[e]
        end = sum(r.steps for r in drawn.records[:e + 1])
        assert w.marks[0][0] == end and w.first + w.cycles - 1 == end + 2
        rows = w.rows
        steps = {k: t for k, t in enumerate(drawn.trace, start=1)}   # cycle -> the model's step
        for i in range(w.cycles):
            cycle = w.first + i
            if rows["step taken"][i]:
                t = steps[cycle]
                assert rows["moved to (a, b)"][i] == (t.a, t.b) and rows["tile there"][i] == int(t.tile)
                assert rows["executed action"][i] == t.action and rows["chosen action"][i] == t.chosen
                assert rows["step counter"][i] == t.step - 1 and rows["episode counter"][i] == t.episode
                assert rows["ends (O, E or limit)"][i] == (t.step == drawn.records[t.episode].steps)
        k = end + 1 - w.first                                         # the cycle after the last step
        assert rows["results.valid"][k] == 1 and rows["record (tile, steps)"][k] == f"{kind}, {rec.steps} steps"
        assert (drawn.out / f"fig39.wave_{'obstacle' if kind == 'O' else 'goal'}.png").read_bytes()[:8] == PNG


def test_a_hand_worked_path_with_a_bump(tmp_path):
    """Right along "SFE": (0,0) -> (0,1) -> (0,2); up from the start of "S\\nE": a bump, then the goal."""
    grid = parse_map("STE", "row")
    q = q_for_actions(grid, 4, 1)
    trace = []
    model_run(grid, q, 1, 5, trace=trace)
    e = episode_path(grid, trace, tmp_path / "p.png")
    assert e.positions == [(0, 0), (0, 1), (0, 2)] and e.last_tile == "E" and e.bumps == e.slips == []
    grid = parse_map("S\nE", "col")
    trace = []
    model_run(grid, q_for_actions(grid, 4, [2, 3]), 1, 5, epsilon=0, trace=trace)   # up at S: the wall
    assert [(t.a, t.b) for t in trace] == [(0, 0)] * 5                               # bumps to the limit
    e = episode_path(grid, trace, tmp_path / "b.png")
    assert e.bumps == [1, 2, 3, 4, 5] and e.last_tile == "S"


def test_pick_without_an_ending_kind():
    recs = [SimpleNamespace(episode=0, last_tile=Tile.T, steps=5), SimpleNamespace(episode=1, last_tile=Tile.E, steps=3)]
    assert pick_episodes(recs, []) == {"E": 1}
    assert visit_counts(parse_map("STE", "r"), [SimpleNamespace(a=0, b=1)], 2).tolist() == [[2, 1, 0]]


def test_a_disagreeing_trace_is_reported(tmp_path, monkeypatch):
    """A hardware run whose trace differs from the model's: equal_to_model false, the first differing step
    named, and the flow's list of differences (which makes it exit 1) has it."""
    from dataclasses import replace

    from qaccel.pictures import hardware
    from qaccel.pictures.report_md import differences, picture_runs
    real = hardware.simulate_amaranth

    def off_by_one(image, start, run, trace=None, **kw):
        out = real(image, start, run, trace=trace, **kw)
        if trace:
            trace[3] = trace[3]._replace(chosen=(trace[3].chosen + 1) % 4)
        return out

    monkeypatch.setattr(hardware, "simulate_amaranth", off_by_one)
    grid = load_map("thesis4x4")
    q = q_for_actions(grid, 4, 3)
    pics = inference_pictures(grid, q, replace(RUN, episodes=5), tmp_path, "x", "a table", waves=False)
    assert not pics.equal_to_model and pics.difference.startswith("trace step 3 differs")
    flow = SimpleNamespace(hardware=pics, thesis_hardware=None, hazard=None)
    assert differences(flow) == [("amaranth backend, pictures of the a table", pics.difference)]
    assert picture_runs(flow) == 1
