"""The qaccel command line: docs/spec.md section 8 output and exit-2 errors without tracebacks."""

import json
import subprocess
import sys

import numpy as np
import pytest

from qaccel.cli import main


@pytest.fixture
def qfile(tmp_path, thesis_q):
    p = tmp_path / "q.npy"
    np.save(p, thesis_q)
    return str(p)


def test_sim_model_json(qfile, capsys):
    assert main(["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", "5",
                 "--max-steps", "100", "--backend", "model", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out == {"episodes": [{"episode": i, "last_tile": "S", "steps": 100, "reward": 0} for i in range(5)],
                   "cycles": None, "backend": "model"}


def test_sim_table_and_summary(qfile, capsys):
    assert main(["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", "3",
                 "--max-steps", "100", "--slippery", "--seed", "7"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split() == ["Episode", "No.", "Last", "tile", "No.", "of", "steps", "Reward"]
    assert "success rate" in out and "mean steps" in out


def test_sim_gymnasium_order(tmp_path, capsys):
    from qaccel.thesis import FIG_3_9_GYM
    p = tmp_path / "gym.npy"
    np.save(p, FIG_3_9_GYM)
    args = ["sim", "--map", "thesis4x4", "--qtable", str(p), "--episodes", "200", "--max-steps", "100",
            "--slippery", "--seed", "3", "--json"]
    assert main(args + ["--qtable-order", "gymnasium"]) == 0
    remapped = json.loads(capsys.readouterr().out)["episodes"]
    assert main(args) == 0
    raw = json.loads(capsys.readouterr().out)["episodes"]
    assert remapped != raw


def test_sim_start_option(tmp_path, capsys):
    q = np.zeros((16, 4))
    q[:, 1] = 1  # always right
    p = tmp_path / "r.npy"
    np.save(p, q)
    assert main(["sim", "--map", "thesis4x4", "--qtable", str(p), "--episodes", "1", "--max-steps", "9",
                 "--start", "3,1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == [
        {"episode": 0, "last_tile": "E", "steps": 2, "reward": 1}]


def test_pack_command(tmp_path, qfile):
    assert main(["pack", "--map", "thesis4x4", "--qtable", qfile, "-o", str(tmp_path / "img")]) == 0
    meta = json.loads((tmp_path / "img" / "image.json").read_text())
    assert meta["depth"] == 16 and meta["word_bits"] == 16
    assert len((tmp_path / "img" / "policy.hex").read_text().split()) == 16


@pytest.mark.parametrize("extra,needle", [
    (["--episodes", "0"], "--episodes 0"),
    (["--max-steps", "0"], "--max-steps 0"),
    (["--epsilon", "65536"], "--epsilon 65536"),
    (["--epsilon", "-1"], "--epsilon -1"),
    (["--seed", "0"], "--seed 0"),
    (["--seed", "4294967296"], "--seed 4294967296"),
    (["--start", "1,1"], "obstacle"),
    (["--start", "x"], "--start"),
    (["--episodes", "300", "--episode-bits", "8"], "--episodes 300: expected a value that fits the 8-bit episode counter"),
    (["--max-steps", "abc"], "expected an integer"),
])
def test_sim_bad_values_exit_2(qfile, capsys, extra, needle):
    base = {"--episodes": "2", "--max-steps": "10"}
    args = ["sim", "--map", "thesis4x4", "--qtable", qfile]
    for k, v in base.items():
        if k not in extra:
            args += [k, v]
    if "abc" in extra:  # argparse's own type errors exit 2 through SystemExit
        with pytest.raises(SystemExit) as stop:
            main(args + extra)
        status = stop.value.code
    else:
        status = main(args + extra)
    assert status == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_bad_qtables_exit_2(tmp_path, capsys):
    cases = {
        "missing.npy": None,
        "shape.npy": np.zeros((15, 4)),
        "nan.npy": np.full((16, 4), np.nan),
        "inf.npy": np.full((16, 4), np.inf),
        "str.npy": np.array([["a"] * 4] * 16),
        "cols.npy": np.zeros((16, 5)),
    }
    for name, arr in cases.items():
        p = tmp_path / name
        if arr is not None:
            np.save(p, arr)
        status = main(["sim", "--map", "thesis4x4", "--qtable", str(p), "--episodes", "1", "--max-steps", "1"])
        err = capsys.readouterr().err
        assert status == 2 and name in err and "Traceback" not in err, (name, err)
    junk = tmp_path / "junk.npy"
    junk.write_bytes(b"not numpy at all")
    assert main(["sim", "--map", "thesis4x4", "--qtable", str(junk), "--episodes", "1", "--max-steps", "1"]) == 2
    assert "junk.npy" in capsys.readouterr().err


def test_console_script_exit_status_without_traceback(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("SX\nTE\n")
    p = subprocess.run([sys.executable, "-m", "qaccel.cli", "sim", "--map", str(bad), "--qtable", "q.npy",
                        "--episodes", "1", "--max-steps", "1"], capture_output=True, text=True)
    assert p.returncode == 2
    assert "bad.txt: line 1, column 2: unknown tile 'X'" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize("content,needle", [
    (None, "no such built-in map or file"),          # a missing file
    ("", "the map is empty"),                         # an empty file
    ("# just a comment\n\n   \n", "the map is empty"),
    ("ST\nT\n", "line 2: row has 1 cells, expected 2"),
    ("SQ\nTE\n", "unknown tile 'Q'"),
    ("TT\nTE\n", "no start"),
    ("SS\nTE\n", "2 starts"),
    ("ST\nTT\n", "no goal"),
    ("S" + "T" * 256 + "E\n", "at most 256x256"),
])
def test_bad_map_files_exit_2(tmp_path, qfile, capsys, content, needle):
    path = tmp_path / "m.txt"
    if content is not None:
        path.write_text(content)
    status = main(["sim", "--map", str(path), "--qtable", qfile, "--episodes", "1", "--max-steps", "1"])
    err = capsys.readouterr().err
    assert status == 2 and str(path) in err and needle in err and "Traceback" not in err, err


def test_start_on_obstacle_or_outside_exit_2(qfile, capsys):
    for start, needle in (("1,1", "obstacle"), ("4,0", "outside the 4x4 grid"), ("3,3", "goal")):
        assert main(["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", "1", "--max-steps", "1",
                     "--start", start]) == 2
        assert needle in capsys.readouterr().err


def test_qtable_for_another_map_exit_2(tmp_path, capsys):
    q = tmp_path / "q8.npy"
    np.save(q, np.zeros((64, 4)))  # an 8x8 table
    assert main(["sim", "--map", "thesis4x4", "--qtable", str(q), "--episodes", "1", "--max-steps", "1"]) == 2
    assert "expected (16, 4) or (16, 8)" in capsys.readouterr().err


def test_sim_vcd_from_the_cli(tmp_path, qfile, capsys):
    vcd = tmp_path / "wave.vcd"
    assert main(["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", "2", "--max-steps", "20",
                 "--backend", "amaranth", "--slippery", "--vcd", str(vcd)]) == 0
    assert "records equal the reference model" in capsys.readouterr().out
    text = vcd.read_text()
    assert "$timescale" in text and "$enddefinitions" in text and "results__valid" in text.replace(".", "__")
    assert main(["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", "1", "--max-steps", "1",
                 "--vcd", str(vcd)]) == 2  # waveforms come from the amaranth backend
    assert "--vcd" in capsys.readouterr().err


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "train" in capsys.readouterr().out


def test_more_bad_values_exit_2(tmp_path, qfile, capsys):
    base = ["--map", "thesis4x4", "--qtable", qfile, "--episodes", "1", "--max-steps", "5"]
    cases = [
        (["sim"] + base + ["--backend", "amaranth", "--vcd", str(tmp_path / "no" / "dir" / "w.vcd")], "--vcd"),
        (["sim"] + base + ["--backend", "amaranth", "--vcd", str(tmp_path)], "--vcd"),
        (["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", str(2**32), "--max-steps", "1"],
         "at most 4294967295"),
        (["sim"] + base + ["--rows", "-1"], "--rows -1"),
        (["train", "--map", "thesis4x4", "-o", "."], "expected a file name"),
        (["train", "--map", "thesis4x4", "-o", ""], "expected a file name"),
        (["synth", "--map", "thesis4x4", "-o", "/proc/qaccel_no"], "/proc/qaccel_no"),
        (["synth", "--map", "thesis4x4", "-o", str(tmp_path / "s"), "--clock-ns", "0"], "--clock-ns"),
        (["synth", "--map", "thesis4x4", "--qtable", qfile, "--actions", "8", "-o", str(tmp_path / "s")],
         "has 4 actions"),
        (["flow", "--episodes", "0", "-o", str(tmp_path / "f")], "--episodes 0"),
        (["flow", "--train-seed", "-1", "-o", str(tmp_path / "f")], "--train-seed -1"),
    ]
    for argv, needle in cases:
        status = main(argv)
        err = capsys.readouterr().err
        assert status == 2 and needle in err and "Traceback" not in err, (argv, err)
    assert not (tmp_path / "f").exists()  # flow refused before doing any work


def test_integers_with_leading_zeros_and_hex(qfile, capsys):
    assert main(["sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", "02", "--max-steps", "0x10",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["steps"] for r in out["episodes"]] == [16, 16]


def test_saturation_reported_by_verilog_and_sim(tmp_path, capsys):
    q = tmp_path / "big.npy"
    np.save(q, np.full((16, 4), 1000.0))
    assert main(["verilog", "--map", "thesis4x4", "--qtable", str(q), "-o", str(tmp_path / "v"),
                 "--value-bits", "4"]) == 0
    assert "16 row maxima saturated" in capsys.readouterr().out
    np.save(q, np.full((16, 4), 1e6))  # beyond 14 signed bits even with F = 0
    assert main(["sim", "--map", "thesis4x4", "--qtable", str(q), "--episodes", "1", "--max-steps", "3",
                 "--backend", "amaranth"]) == 0
    assert "row maxima saturated at V=14" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [[c] for c in ("train", "learn", "pack", "sim", "verilog", "synth", "flow", "layout",
                                                    "faults")]
                         + [["learn", "--map", "thesis4x4", "--episodes", "1"], ["flow", "--fpga", "none"],
                            ["board", "build", "--board", "icebreaker", "--map", "thesis4x4"]])
def test_a_bad_option_prints_the_subcommand_usage(argv, capsys):
    """An unknown option is exit 2 with the (sub)command's usage and name, never the top-level usage."""
    command = " ".join(a for a in argv if not a.startswith("-") and a not in ("thesis4x4", "1", "none", "icebreaker"))
    with pytest.raises(SystemExit) as stop:
        main(argv + ["--no-such-option"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: qaccel {command} ") and f"\nqaccel {command}: error: " in err
    assert "usage: qaccel [-h] COMMAND" not in err
