"""``qaccel synth`` of the section 11 designs (docs/spec.md 11.1-11.3): walls from the map, ``--starts
random`` (inference and learner), ``--ties random`` and ``--wall-reward`` (learner): each synthesises
the design with those inputs, and is refused where it does not apply."""

import json
import subprocess
import sys

MAP = "STTW\nTWTT\nTTTE\n"


def qaccel(*args):
    return subprocess.run([sys.executable, "-m", "qaccel.cli", *args], capture_output=True, text=True)


def test_exploring_starts_add_the_draw_logic_to_the_inference_top(tmp_path):
    (tmp_path / "w.txt").write_text(MAP)
    flops = {}
    for starts in ("fixed", "random"):
        out = tmp_path / starts
        res = qaccel("synth", "--map", str(tmp_path / "w.txt"), "--starts", starts, "-o", str(out), "--quiet")
        assert res.returncode == 0, res.stderr
        rep = json.loads((out / "report.json").read_text())
        flops[starts] = rep["asic"]["total_flip_flops"]
        assert rep["asic"]["total_um2"] > 0
    # the draws need the PRNG even without epsilon or slip, and a draw counter: more flip-flops
    assert flops["random"] > flops["fixed"]


def test_learner_options_are_refused_on_the_inference_tops(tmp_path):
    for flag in (["--ties", "random"], ["--wall-reward"]):
        res = qaccel("synth", "--map", "thesis4x4", *flag, "-o", str(tmp_path / "x"))
        assert res.returncode == 2 and "only with --learn" in res.stderr
