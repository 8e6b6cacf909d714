"""``qaccel study``'s metrics.json (docs/metrics.md, "Studies") against the study.json beside it, read
here and summed up again from its runs; names past the registered points refused; report.md's
picture and text chart; the text chart (qaccel/pictures/study_text.py) on hand-made studies."""

import json

import pytest

import qaccel.runs.study as study_runs
from qaccel.cli import main
from qaccel.pictures.study_text import study_chart
from qaccel.report.metrics import METRICS, STUDY_POINTS, study_metrics, write_metrics

from conftest import status, serial

TINY = "STT\nTWE\n"


def expected_metrics(study):
    """What metrics.json must hold for ``study`` (study.json's object), from each point's runs."""
    want = {"qaccel__study__points": len(study["points"]), "qaccel__study__seeds": len(study["seeds"]),
            "qaccel__study__episodes": study["episodes"], "qaccel__study__every": study["every"],
            "qaccel__study__optimal": study["optimal"], "qaccel__study__q_tol": study["q_tol"]}
    for i, p in enumerate(study["points"]):
        want[f"qaccel__study__point__{i}__x"] = p["x"]
        if "density" in p:
            want[f"qaccel__study__point__{i}__density"] = p["density"]
        for measure in ("policy", "value"):
            done = [r[measure] for r in p["runs"] if r[measure] is not None]
            key = f"qaccel__study__point__{i}__{measure}"
            want[f"{key}__episodes__mean"] = sum(done) / len(done) if done else None
            want[f"{key}__episodes__min"] = min(done) if done else None
            want[f"{key}__episodes__max"] = max(done) if done else None
            want[f"{key}__reached"] = len(done)
    return want


def run_study(argv, out):
    assert main(argv + ["-o", str(out), "--quiet"]) == 0
    return json.loads((out / "study.json").read_text()), json.loads((out / "metrics.json").read_text())


def check_metrics(study, metrics):
    tools = metrics.pop("tools")
    units = metrics.pop("units")
    assert metrics == expected_metrics(study)
    assert units == {name: METRICS[name][0] for name in metrics}
    assert tools and all(isinstance(k, str) for k in tools)


def test_sweep_metrics_equal_its_study_json(tmp_path, monkeypatch):
    monkeypatch.setattr(study_runs, "run_tasks", serial)
    room = tmp_path / "tiny.txt"
    room.write_text(TINY)
    study, metrics = run_study(["study", "alpha", "--map", str(room), "--values", "0.3,0.9", "--seeds", "2",
                                "--episodes", "12", "--every", "4", "--max-steps", "12"], tmp_path / "o")
    assert [p["x"] for p in study["points"]] == [0.3, 0.9]
    assert (metrics["qaccel__study__points"], metrics["qaccel__study__seeds"]) == (2, 2)
    assert (metrics["qaccel__study__point__0__x"], metrics["qaccel__study__point__1__x"]) == (0.3, 0.9)
    assert metrics["units"]["qaccel__study__point__1__policy__episodes__mean"] == "episodes"
    assert metrics["units"]["qaccel__study__point__0__x"] == "1"
    assert any(metrics[f"qaccel__study__point__{i}__policy__reached"] for i in (0, 1))
    assert "qaccel__study__point__2__x" not in metrics
    check_metrics(study, metrics)


def test_obstacles_and_transfer_metrics_equal_their_study_json(tmp_path, monkeypatch):
    monkeypatch.setattr(study_runs, "run_tasks", serial)
    study, metrics = run_study(["study", "obstacles", "--size", "4", "--densities", "0,0.2", "--seeds", "2",
                                "--episodes", "20", "--every", "10"], tmp_path / "a")
    assert (metrics["qaccel__study__point__0__density"], metrics["qaccel__study__point__1__density"]) == (0.0, 0.2)
    assert metrics["qaccel__study__point__0__x"] == 0
    check_metrics(study, metrics)
    room = tmp_path / "tiny.txt"
    room.write_text("STT\nTTE\n")
    study, metrics = run_study(["study", "transfer", "--map", str(room), "--move-goal", "0,2", "--seeds", "2",
                                "--episodes", "12", "--every", "4"], tmp_path / "b")
    assert [metrics[f"qaccel__study__point__{i}__x"] for i in (0, 1)] == [0, 1]
    assert not any("density" in k for k in metrics)
    check_metrics(study, metrics)


def test_report_embeds_the_plot_and_the_text_chart(tmp_path, monkeypatch):
    monkeypatch.setattr(study_runs, "run_tasks", serial)
    room = tmp_path / "tiny.txt"
    room.write_text(TINY)
    out = tmp_path / "o"
    study, _ = run_study(["study", "gamma", "--map", str(room), "--values", "0.5,0.9", "--seeds", "1",
                          "--episodes", "8", "--every", "4"], out)
    report = (out / "report.md").read_text().splitlines()
    assert any(s.startswith("![study gamma") and s.endswith("](study.png)") for s in report)
    first = report.index("```")
    last = report.index("```", first + 1)
    assert report[first + 1:last] == study_chart(study)
    assert report[first + 1] == "study gamma: episodes to convergence against x = gamma (discount)"
    assert (out / "study.png").read_bytes()[:4] == b"\x89PNG"


def test_names_past_the_registered_points_are_refused(tmp_path):
    last = STUDY_POINTS - 1
    write_metrics(tmp_path / "ok.json", {f"qaccel__study__point__{last}__x": 0.5})
    for name in (f"qaccel__study__point__{STUDY_POINTS}__x", "qaccel__study__point__1__policy__episodes__median",
                 "qaccel__study__point__01__x", "qaccel__study__point__x"):
        with pytest.raises(ValueError, match=name):
            write_metrics(tmp_path / "bad.json", {name: 1})
    assert not (tmp_path / "bad.json").exists()
    point = {"x": 0.5, "policy": {"mean": None, "min": None, "max": None, "reached": 0, "runs": 1}}
    point["value"] = point["policy"]
    study = {"seeds": [1], "episodes": 4, "every": 2, "optimal": 1.0, "q_tol": 0.01}
    assert len(study_metrics({**study, "points": [point] * STUDY_POINTS})) == 6 + 9 * STUDY_POINTS
    with pytest.raises(ValueError, match=str(STUDY_POINTS)):
        study_metrics({**study, "points": [point] * (STUDY_POINTS + 1)})


def test_more_points_than_metrics_json_names_is_exit_2_before_any_run(tmp_path, capsys):
    values = ",".join(str((k + 1) / 1000) for k in range(STUDY_POINTS + 1))
    out = tmp_path / "o"
    assert status(["study", "alpha", "--map", "thesis4x4", "--values", values, "--episodes", "4", "--every", "2",
                   "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--values" in err and f"at most {STUDY_POINTS}" in err and "Traceback" not in err
    assert not out.exists()
    densities = ",".join(str(k / 1000) for k in range(STUDY_POINTS + 1))
    assert status(["study", "obstacles", "--densities", densities, "--episodes", "4", "--every", "2",
                   "-o", str(out)]) == 2
    assert "--densities" in capsys.readouterr().err
    assert not out.exists()


def _stats(mean, lo, hi, reached, runs):
    return {"mean": mean, "min": lo, "max": hi, "reached": reached, "runs": runs}


NONE2 = _stats(None, None, None, 0, 2)


def test_text_chart_by_hand():
    """Width 10 on 0..100 episodes: a column every 10 episodes; [ and ] at the least and the most,
    * at the mean (over [ or ] when they meet), no bar where no seed converged."""
    study = {"study": "gamma", "episodes": 100, "optimal": 1.0, "q_tol": 0.01, "points": [
        {"x": 0.5, "label": "gamma 0.5", "policy": _stats(30.0, 20, 40, 2, 2), "value": NONE2},
        {"x": 1.0, "label": "gamma 1.0", "policy": _stats(50.0, 50, 50, 1, 2), "value": _stats(90.0, 80, 100, 2, 2)}]}
    assert study_chart(study, width=10) == [
        "study gamma: episodes to convergence against x = gamma (discount)",
        "mean [min, max] over the seeds that converged, converged/seeds",
        "policy: at least 1.0 of the starts optimal from then on",
        "  0.5  30.0 [20, 40] 2/2   |  [*]      |",
        "  1    50.0 [50, 50] 1/2   |     *     |",
        "values: every later largest |Q change| below 0.01",
        "  0.5  none 0/2",
        "  1    90.0 [80, 100] 2/2  |        [*]|",
        "                            0       100 episodes",
    ]


def test_text_chart_names_obstacle_and_transfer_points():
    walls = {"study": "obstacles", "episodes": 40, "optimal": 0.9, "q_tol": 0.05, "points": [
        {"x": 6.5, "density": 0.2, "label": "density 0.2", "policy": _stats(20.0, 0, 40, 2, 2), "value": NONE2}]}
    lines = study_chart(walls, width=4)
    assert lines[0] == "study obstacles: episodes to convergence against x = walls (mean over the seeds' maps)"
    assert lines[3] == "  6.5 (density 0.2)  20.0 [0, 40] 2/2  |[-*-]|"
    assert lines[5] == "  6.5 (density 0.2)  none 0/2"
    table = {"study": "transfer", "episodes": 10, "optimal": 1.0, "q_tol": 0.01, "points": [
        {"x": 0, "label": "from zero", "policy": _stats(10.0, 10, 10, 1, 1), "value": NONE2}]}
    assert study_chart(table, width=2)[3] == "  from zero  10.0 [10, 10] 1/1  |  *|"
