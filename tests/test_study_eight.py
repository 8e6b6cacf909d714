"""A study's sweep as one eight-learner job (docs/spec.md 12.2, ``--agents 8``; per-run settings,
section 9.7): the JSON of ``qaccel study alpha --agents 8`` on amaranth and Verilator equals the
one-learner model's (which takes its checkpoints from one traced run, not from per-checkpoint runs),
the job really is one (or few) hardware jobs, and what a job cannot share is refused with exit 2."""

import json

import pytest

import qaccel.runs.study as study_runs
from qaccel.cli import main
from qaccel.learnconfig import MAX_RUNS

from conftest import status

ROOM = "STTT\nTWTT\nTTWE\n"


def study_json(argv, capsys):
    assert main(argv + ["--json", "--quiet"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture
def room(tmp_path):
    path = tmp_path / "room.txt"
    path.write_text(ROOM)
    return str(path)


def argv(room, tmp_path, *more):
    return ["study", "alpha", "--map", room, "--rewards", "warehouse", "--values", "0.2,0.9", "--seeds", "3",
            "--episodes", "60", "--every", "10", "--optimal", "0.9", "-o", str(tmp_path / "out"), *more]


@pytest.mark.parametrize("backend", ["amaranth", "verilator"])
def test_a_sweep_on_the_eight_learners_equals_the_model(backend, room, tmp_path, capsys, monkeypatch):
    jobs = []
    real = study_runs.learn_settings_on
    monkeypatch.setattr(study_runs, "learn_settings_on",
                        lambda b, g, runs, **kw: jobs.append(len(runs)) or real(b, g, runs, **kw))
    monkeypatch.setattr(study_runs, "run_tasks", lambda fn, args, **kw: [fn(a) for a in args])
    want = study_json(argv(room, tmp_path), capsys)
    got = study_json(argv(room, tmp_path, "--agents", "8", "--backend", backend), capsys)
    assert jobs == [2 * 3 * 6]              # every (value, seed, checkpoint) a run of one job
    assert got.pop("agents") == 8 and got.pop("backend") == backend and want.pop("backend") == "model"
    assert got == want
    assert any(p["policy"]["reached"] for p in want["points"])      # a study that measured something


def test_a_sweep_larger_than_one_job_is_split(room, tmp_path, capsys, monkeypatch):
    """More (value, seed, checkpoint) runs than a job holds: tasks of whole (value, seed) runs of at most
    255 runs each, the JSON still the model's."""
    jobs = []
    real = study_runs.learn_settings_on
    monkeypatch.setattr(study_runs, "learn_settings_on",
                        lambda b, g, runs, **kw: jobs.append(len(runs)) or real(b, g, runs, **kw))
    monkeypatch.setattr(study_runs, "run_tasks", lambda fn, args, **kw: [fn(a) for a in args])
    more = ["--values", "0.2,0.5,0.9", "--seeds", "9", "--episodes", "100", "--every", "10"]
    want = study_json(argv(room, tmp_path) + more, capsys)
    got = study_json(argv(room, tmp_path, "--agents", "8") + more, capsys)
    assert sum(jobs) == 3 * 9 * 10 and len(jobs) == 2 and max(jobs) <= MAX_RUNS
    assert got.pop("agents") == 8
    assert got == want


@pytest.mark.parametrize("extra, needle", [
    (["obstacles", "--size", "4"], "--agents 8 with study obstacles"),
    (["transfer", "--map", "thesis4x4", "--move-goal", "0,3"], "--agents 8 with study transfer"),
])
def test_studies_whose_runs_differ_in_map_or_table_are_refused(extra, needle, capsys):
    assert status(["study", *extra, "--episodes", "10", "--every", "5", "--agents", "8"]) == 2
    assert needle in capsys.readouterr().err


def test_other_agent_counts_and_the_gate_backend_are_refused(room, tmp_path, capsys):
    assert status(argv(room, tmp_path, "--agents", "3")) == 2
    assert "--agents 3: expected 1 or 8" in capsys.readouterr().err
    assert status(argv(room, tmp_path, "--agents", "8", "--backend", "gate")) == 2
    capsys.readouterr()
