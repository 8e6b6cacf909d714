"""``qaccel synth --learn --fold ALPHA,GAMMA``: the classic learner with alpha_q and gamma_q as its
constants (QLearner(hyper=...), docs/spec.md 9.6), reached from the command line. The synthesis itself
is replaced by a recorder here (Yosys takes minutes); that the folded design learns what the model does
is tests/gateware/test_learner.py::test_constant_hyperparameters_give_the_same_run."""

import pytest

from gateware.learn.learner import QLearner
from gateware.learn.pipelined import PipelinedLearner
from qaccel.backends.amaranth.learner import build
from qaccel.cli import main
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map


def test_fold_reaches_the_design_with_the_quantised_values(monkeypatch, tmp_path, capsys):
    """The values are quantised as qaccel learn's (LearnConfig), the design built is QLearner with
    hyper = (alpha_q, gamma_q), and the run goes to its own folder."""
    import qaccel.flow.learn as flow_learn

    seen = {}

    def record(design, top, outdir, **kw):
        seen.update(design=design, outdir=outdir)
        raise SystemExit(0)       # stop before Yosys

    monkeypatch.setattr(flow_learn, "synthesize", record)
    with pytest.raises(SystemExit):
        main(["synth", "--learn", "--map", "thesis4x4", "--fold", "0.25,0.9", "-o", str(tmp_path / "f")])
    want = LearnConfig.make(1, 1, alpha=0.25, gamma=0.9)
    design = seen["design"]
    assert isinstance(design, QLearner) and design.hyper == (want.alpha_q, want.gamma_q)
    assert want.alpha_q == 0.25 * 65536 and want.gamma_q == round(0.9 * 65536)
    # without --fold: run-time inputs
    seen.clear()
    with pytest.raises(SystemExit):
        main(["synth", "--learn", "--learner", "classic", "--map", "thesis4x4", "-o", str(tmp_path / "r")])
    assert seen["design"].hyper is None
    # without --learner either: the pipelined learner, the default (docs/spec.md 9.9)
    seen.clear()
    with pytest.raises(SystemExit):
        main(["synth", "--learn", "--map", "thesis4x4", "-o", str(tmp_path / "p")])
    assert isinstance(seen["design"], PipelinedLearner)
    assert build(load_map("thesis4x4"), want, constant_hyper=True).hyper == design.hyper


@pytest.mark.parametrize("argv,flag", [
    (["--fold", "2,0.9"], "--fold 2,0.9: alpha"),
    (["--fold", "0.1,1.5"], "--fold 0.1,1.5: gamma"),
    (["--fold", "0.1"], "--fold: expected two numbers ALPHA,GAMMA"),
    (["--fold", "0.1,0.9", "--learner", "pipelined"], "--fold with --learner pipelined"),
    (["--fold", "0.1,0.9", "--agents", "8"], "--fold with --agents 8"),
])
def test_fold_refusals_exit_2(argv, flag, tmp_path, capsys):
    try:
        status = main(["synth", "--learn", "--map", "thesis4x4", *argv, "-o", str(tmp_path / "x")])
    except SystemExit as exc:       # argparse's own refusal of the value's form
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
