"""``qaccel learn --learner pipelined`` and ``--lag`` (docs/spec.md sections 9.8 and 9.9): the JSON, the
check against the model in both modes, and exit 2 naming the option for what a learner does not run."""

import json

import pytest

from qaccel.cli import main
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map
from sw.lagged import learn_lagged

THESIS = ["learn", "--map", "thesis4x4", "--episodes", "150", "--slippery", "--seed", "2"]


def model(lag):
    """The lagged model's run of THESIS (150 episodes: enough goals reached for the lags to differ)."""
    return learn_lagged(load_map("thesis4x4"), LearnConfig.make(150, 100, slippery=True, seed=2), lag=lag)


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:          # argparse's own refusals
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("lag", [0, 3])
def test_json_equals_the_lagged_model(lag, capsys):
    code, out, err = run(THESIS + ["--backend", "amaranth", "--learner", "pipelined", "--lag", str(lag), "--json"],
                         capsys)
    assert code == 0, err
    got = json.loads(out)
    want = model(lag)
    assert got["q"] == want.q.tolist() and got["learner"] == "pipelined" and got["lag"] == lag
    assert [e["steps"] for e in got["episodes"]] == [r.steps for r in want.records]
    assert got["cycles"] >= want.steps + 6
    if lag:
        assert got["cycles"] == want.steps + 6
        assert got["q"] != model(0).q.tolist()                              # the lag was not ignored


def test_model_runs_any_lag(capsys):
    code, out, _ = run(THESIS + ["--lag", "2", "--json"], capsys)
    assert code == 0
    want = model(2)
    assert json.loads(out)["q"] == want.q.tolist() != model(0).q.tolist()   # the lag was not ignored


def test_table_output_names_learner_and_lag(capsys):
    code, out, _ = run(THESIS + ["--backend", "amaranth", "--learner", "pipelined", "--lag", "3", "--rows", "0"],
                       capsys)
    assert code == 0 and "pipelined learner, lag 3" in out and "updates per cycle" in out


@pytest.mark.parametrize("extra, named", [
    (["--backend", "amaranth", "--learner", "pipelined", "--lag", "2"], "--lag 2"),
    (["--backend", "amaranth", "--learner", "classic", "--lag", "3"], "--lag 3"),
    (["--backend", "amaranth", "--lag", "4"], "--lag 4"),
    (["--backend", "amaranth", "--learner", "pipelined", "--algo", "sarsa", "--lag", "3"], "--lag 3"),
    (["--algo", "sarsa", "--lag", "1"], "--lag"),
    (["--lag", "-1"], "--lag"),
    (["--backend", "amaranth", "--learner", "pipelined", "--ecc", "parity"], "--ecc parity"),
    (["--backend", "amaranth", "--learner", "pipelined", "--agents", "8"], "--agents 8"),
    (["--backend", "amaranth", "--learner", "fast"], "--learner"),
])
def test_refused(extra, named, capsys):
    code, _, err = run(THESIS + extra, capsys)
    assert code == 2 and named in err and "Traceback" not in err


def test_synth_learner_needs_learn(capsys):
    code, _, err = run(["synth", "--map", "thesis4x4", "--learner", "pipelined"], capsys)
    assert code == 2 and "--learner pipelined --lag 0: only with --learn" in err


def test_synth_pipelined_learner(tmp_path, capsys):
    """`qaccel synth --learn --learner pipelined`: the 3-stage design synthesised, its Q table the
    16 rows x 4 entries x 16 bits it holds (in flip-flops for the ASIC), its report and metrics."""
    code, out, err = run(["synth", "--learn", "--learner", "pipelined", "--map", "thesis4x4", "-o", str(tmp_path)],
                         capsys)
    assert code == 0, err
    assert "plearner_top (3 update stages)" in out
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["design"]["name"] == "plearner_top"
    assert report["asic"]["blocks"]["q_ram"]["flip_flops"] >= 16 * 4 * 16
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["qaccel__learn__fmax__mhz"] > 0


@pytest.mark.parametrize("extra, learner", [([], "pipelined"), (["--lag", "3"], "pipelined"),
                                            (["--ecc", "parity"], "classic"), (["--algo", "double"], "classic")])
def test_the_default_learner(extra, learner, capsys):
    """No ``--learner`` (docs/spec.md 9.9): the pipelined learner wherever it runs the run, else the classic
    one (a memory code; ``--algo double``, the classic learner's double form); either way the run equals
    the model's."""
    argv = ["learn", "--map", "thesis4x4", "--episodes", "30", "--slippery", "--seed", "2", "--json"] + extra
    code, out, err = run(argv + ["--backend", "amaranth"], capsys)
    assert code == 0, err
    got = json.loads(out)
    code, out, err = run([a for a in argv if a not in ("--ecc", "parity")], capsys)   # the model has no code
    assert code == 0, err
    want = json.loads(out)
    assert got["q"] == want["q"] and [{k: v for k, v in e.items() if k != "ecc_error"} for e in got["episodes"]] \
        == want["episodes"]
    assert got.get("learner", "classic") == learner
    code, out, _ = run([a for a in argv if a != "--json"] + ["--backend", "amaranth", "--rows", "0"], capsys)
    assert code == 0 and f"{learner} learner" in out
