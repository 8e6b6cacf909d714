"""``--quiet`` (docs/spec.md section 8.1): nothing on stdout on success, no progress lines; warnings and
errors still on stderr, exit status unchanged. The long commands (flow, layout, board build) are run with
their library call replaced by one that only says a progress line."""

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from qaccel import tools
from qaccel.cli import main


@pytest.fixture
def tiny(tmp_path):
    """A 2x2 map and a Q-table for it (always right, then down)."""
    m = tmp_path / "m.txt"
    m.write_text("ST\nTE\n")
    q = np.zeros((4, 4))
    q[:, 1] = 1
    q[1, 3] = 2
    np.save(tmp_path / "q.npy", q)
    return str(m), str(tmp_path / "q.npy")


def quiet_run(capsys, argv, status=0):
    """Run ``argv`` with ``--quiet``: the exit status and stderr; stdout must be empty."""
    assert main(argv + ["--quiet"]) == status
    cap = capsys.readouterr()
    assert cap.out == "", cap.out
    return cap.err


def test_say_and_quiet(capsys):
    tools.say("training ...")
    tools.say("placement ...", "layout")
    assert capsys.readouterr().err == "[flow] training ...\n[layout] placement ...\n"
    with tools.quiet():
        tools.say("not shown")
        with tools.quiet(False):  # an inner command without --quiet leaves the outer setting alone
            tools.say("not shown either")
        # processes started within are quiet too (Background, the sweep's pool)
        child = subprocess.run([sys.executable, "-c", "from qaccel.tools import say; say('child')"],
                               capture_output=True, text=True, check=True)
        assert child.stderr == ""
    tools.say("shown again")
    assert capsys.readouterr().err == "[flow] shown again\n"


def test_sim_quiet(capsys, tiny):
    m, q = tiny
    run = ["sim", "--map", m, "--qtable", q, "--episodes", "2", "--max-steps", "5"]
    assert quiet_run(capsys, run) == ""
    assert quiet_run(capsys, run + ["--json"]) == ""
    assert quiet_run(capsys, run + ["--backend", "amaranth", "--slippery"]) == ""  # checked against the model
    assert main(run + ["--backend", "amaranth"]) == 0
    assert "records equal the reference model" in capsys.readouterr().out


def test_sim_quiet_still_reports_a_mismatch(capsys, tiny, monkeypatch):
    from qaccel.backends.registry import BACKENDS
    m, q = tiny
    real = BACKENDS["amaranth"].inference

    def wrong(grid, q, image, run, **options):
        records, cycles = real(grid, q, image, run, **options)
        return records[:-1], cycles
    monkeypatch.setattr(BACKENDS["amaranth"], "inference", wrong)
    err = quiet_run(capsys, ["sim", "--map", m, "--qtable", q, "--episodes", "2", "--max-steps", "5",
                             "--backend", "amaranth"], status=1)
    assert "MISMATCH" in err


def test_learn_quiet(capsys, tiny, tmp_path):
    m, _ = tiny
    assert quiet_run(capsys, ["learn", "--map", m, "--episodes", "5"]) == ""
    assert quiet_run(capsys, ["learn", "--map", m, "--episodes", "5", "--json"]) == ""
    out = tmp_path / "l.npy"
    assert quiet_run(capsys, ["learn", "--map", m, "--episodes", "5", "--agents", "8", "-o", str(out)]) == ""
    assert out.is_file() and (tmp_path / "l.agents.npy").is_file() and (tmp_path / "l.policy.png").is_file()
    # a warning still goes to stderr
    err = quiet_run(capsys, ["learn", "--map", m, "--episodes", "20", "--q-bits", "4", "--reward-step", "-7",
                             "--reward-obstacle", "-7", "--reward-goal", "7"])
    assert "warning" in err and "--q-bits" in err
    # and an error is still exit 2 with its message
    assert main(["learn", "--map", m, "--episodes", "5", "--netlist", "x.v", "--quiet"]) == 2
    assert "--netlist x.v: only with --backend gate" in capsys.readouterr().err


def test_train_quiet(capsys, tiny, tmp_path):
    m, _ = tiny
    assert quiet_run(capsys, ["train", "--map", m, "-o", str(tmp_path / "t.npy"), "--episodes", "20",
                              "--no-plots"]) == ""


def test_faults_quiet(capsys, tiny):
    m, q = tiny
    assert quiet_run(capsys, ["faults", "--map", m, "--qtable", q, "--ecc", "secded", "--upsets", "3",
                              "--backend", "amaranth", "--episodes", "2", "--max-steps", "5"]) == ""


def test_synth_quiet(capsys, tiny, tmp_path):
    m, q = tiny
    out = tmp_path / "s"
    quiet_run(capsys, ["synth", "--map", m, "--qtable", q, "-o", str(out)])  # (stderr: qaccel.synth's own lines)
    assert (out / "report.json").is_file() and (out / "metrics.json").is_file()


def test_flow_quiet(capsys, monkeypatch, tmp_path):
    import qaccel.flow.run as flow_run

    def fake_flow(config):
        flow_run.say(f"training {config.train_episodes} slippery episodes ...")
        return SimpleNamespace()
    monkeypatch.setattr(flow_run, "run_flow", fake_flow)
    assert quiet_run(capsys, ["flow", "--fpga", "none", "-o", str(tmp_path / "f")]) == ""


def test_layout_quiet(capsys, monkeypatch, tiny, tmp_path):
    import qaccel.layout as layout
    import qaccel.layout.outputs as outputs
    import qaccel.layout.stages as stages
    from qaccel.commands import layout as command
    m, q = tiny
    monkeypatch.setattr(command, "inference", lambda args, grid, out: ("synth", None))

    def fake_layout(synth, out, gate_run=None, density=None, timeout=None):
        stages.say("placement ...", "layout")
        return SimpleNamespace(top="qaccel_top", drc=SimpleNamespace(errors=0), lvs=SimpleNamespace(errors=0))
    monkeypatch.setattr(layout, "layout_design", fake_layout)
    monkeypatch.setattr(outputs, "write_outputs", lambda res, title: None)
    monkeypatch.setattr("qaccel.layout.result.layout_problems", lambda res: [])
    assert quiet_run(capsys, ["layout", "--map", m, "--qtable", q, "-o", str(tmp_path / "l")]) == ""


def test_board_build_quiet(capsys, monkeypatch, tiny, tmp_path):
    from qaccel.commands import board
    m, q = tiny
    rep = {"clock_mhz": 12.0, "fmax_mhz": 40.0, "board_clock_mhz": 12.0, "link_fmax_mhz": 50.0, "timing_met": True,
           "logic_cells": 100, "brams": 1, "baud": 115200, "records_per_second": 1000.0,
           "load_seconds": {"env": 0.01, "policy": 0.01}, "seconds": 1.0}

    def fake_build(*args, **kwargs):
        tools.say("nextpnr ...", "board")
        return SimpleNamespace(**rep)
    monkeypatch.setattr(board, "build_board", fake_build)
    out = tmp_path / "b"
    assert quiet_run(capsys, ["board", "build", "--board", "icebreaker", "--map", m, "--qtable", q,
                              "-o", str(out)]) == ""
    assert (out / "metrics.json").is_file()
