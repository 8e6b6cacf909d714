"""``qaccel learn`` (docs/spec.md section 9.4): the JSON object, -o and --qtable-init round trips, the
hardware-backend check, and exit 2 naming the flag for every bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from qaccel.runs import learning
from qaccel.cli import main
from qaccel.learnconfig import LearnConfig
from qaccel.backends.amaranth import backend as amaranth_backend
from qaccel.backends.iverilog import backend as icarus_backend
from qaccel.backends.registry import BACKENDS, names
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map
from qaccel.record import Record
from qaccel.tiles import Tile
from sw.learn import LearnResult, learn

THESIS = ["learn", "--map", "thesis4x4"]


def learn_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def status_and_err(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: exit 2 with its usage message
        code = exc.code
    return code, capsys.readouterr().err


def test_json_object(capsys):
    out = learn_json(capsys, *THESIS, "--episodes", "30", "--slippery", "--seed", "4")
    assert list(out) == ["episodes", "q", "policy", "saturated", "cycles", "backend"]
    assert len(out["episodes"]) == 30 and out["episodes"][0]["episode"] == 0
    assert set(out["episodes"][0]) == {"episode", "last_tile", "steps", "reward"}
    assert len(out["q"]) == 16 and all(len(row) == 4 and all(isinstance(v, int) for v in row) for row in out["q"])
    assert len(out["policy"]) == 16 and all(isinstance(w, int) for w in out["policy"])
    assert (out["saturated"], out["cycles"], out["backend"]) == (False, None, "model")
    grid = load_map("thesis4x4")
    want = learn(grid, LearnConfig.make(30, slippery=True, seed=4, grid=grid))
    assert [Record.from_dict(d) for d in out["episodes"]] == want.records
    assert out["q"] == want.q.tolist() and out["policy"] == want.policy


def test_options_reach_the_config(capsys):
    args = ["--episodes", "40", "--max-steps", "25", "--algo", "sarsa", "--alpha", "0.3", "--gamma", "0.9",
            "--epsilon-start", "0.8", "--epsilon-decay", "0.9", "--epsilon-min", "0.05", "--rewards", "warehouse",
            "--reward-goal", "50", "--q-bits", "12", "--slippery", "--seed", "77", "--start", "1,0",
            "--actions", "8"]
    out = learn_json(capsys, *THESIS, *args)
    grid = load_map("thesis4x4", (1, 0))
    from qaccel.rewards import Rewards
    cfg = LearnConfig.make(40, 25, algo="sarsa", alpha=0.3, gamma=0.9, epsilon_start=0.8, epsilon_decay=0.9,
                           epsilon_min=0.05, rewards=Rewards(-1, -20, 50), q_bits=12, slippery=True, seed=77,
                           n_actions=8)
    assert cfg.q_frac == 4  # max(|R|, 1) = 50 <= 2^(12-2-F) = 64 at F = 4
    want = learn(grid, cfg)
    assert out["q"] == want.q.tolist() and [Record.from_dict(d) for d in out["episodes"]] == want.records
    assert len(out["q"][0]) == 8


def test_table_and_summary(capsys):
    assert main(THESIS + ["--episodes", "50", "--slippery", "--rows", "3"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].split() == ["Episode", "No.", "Last", "tile", "No.", "of", "steps", "Reward"]
    assert "... 47 more episodes" in out
    assert "success rate" in lines[-1] and "saturated: false" in lines[-1] and "updates" in lines[-1]


def test_saturated_run_warns(capsys):
    argv = THESIS + ["--episodes", "50", "--q-bits", "4", "--reward-step", "-7", "--reward-obstacle", "-7",
                     "--reward-goal", "7"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert "saturated: true" in cap.out
    assert "warning" in cap.err and "--q-bits" in cap.err
    assert learn_json(capsys, *argv)["saturated"] is True


def test_out_round_trip_through_sim(tmp_path, capsys):
    out = tmp_path / "q.npy"
    res = learn_json(capsys, *THESIS, "--episodes", "300", "--slippery", "-o", str(out))
    q = np.load(out)
    assert q.dtype == np.float64 and np.array_equal(q * 2 ** 14, np.array(res["q"]))
    curve = tmp_path / "q.curve.png"
    assert curve.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The table is loadable by qaccel sim, whose greedy actions are the policy words' action fields.
    assert main(["sim", "--map", "thesis4x4", "--qtable", str(out), "--episodes", "200", "--max-steps", "100",
                 "--slippery", "--seed", "5", "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)["episodes"]
    from sw.model import run
    assert [Record.from_dict(d) for d in sim] == run(load_map("thesis4x4"), q, 200, 100, seed=5, slippery=True)
    assert list(np.argmax(q, axis=1)) == [w >> 16 for w in res["policy"]]


def test_out_name_without_suffix(tmp_path, capsys):
    assert main(THESIS + ["--episodes", "5", "-o", str(tmp_path / "run")]) == 0
    assert (tmp_path / "run.npy").is_file() and (tmp_path / "run.curve.png").is_file()
    assert "wrote" in capsys.readouterr().out


def test_qtable_init_starts_a_new_run_from_the_table(tmp_path, capsys):
    grid = load_map("thesis4x4")
    first = tmp_path / "first.npy"
    learn_json(capsys, *THESIS, "--episodes", "200", "--slippery", "-o", str(first))
    cont = learn_json(capsys, *THESIS, "--episodes", "100", "--slippery", "--qtable-init", str(first))
    # The file round trip is exact (q / 2^F in float64 quantises back to q), and the run is a new run from
    # that table: epsilon restarts at e0 and the PRNG at the seed, records count from episode 0.
    q200 = learn(grid, LearnConfig.make(200, slippery=True, grid=grid)).q
    assert np.array_equal(np.load(first) * 2 ** 14, q200)
    want = learn(grid, LearnConfig.make(100, slippery=True, grid=grid), q_init=q200)
    assert cont["q"] == want.q.tolist() and cont["episodes"][0]["episode"] == 0
    # Hence learning 200 and then 100 more is NOT one run of 300 episodes.
    assert cont["q"] != learn(grid, LearnConfig.make(300, slippery=True, grid=grid)).q.tolist()


def test_qtable_init_greedy_deterministic_continues_exactly(tmp_path, capsys):
    # Greedy (epsilon 0) and not slippery: neither the threshold nor the PRNG matters, so 20 then 20
    # episodes equal one run of 40.
    m = tmp_path / "corridor.txt"
    m.write_text("STTTE\n")
    common = ["learn", "--map", str(m), "--max-steps", "30", "--epsilon-start", "0", "--epsilon-min", "0",
              "--reward-step", "-1"]
    first = tmp_path / "a.npy"
    learn_json(capsys, *common, "--episodes", "20", "-o", str(first))
    cont = learn_json(capsys, *common, "--episodes", "20", "--qtable-init", str(first))
    whole = learn_json(capsys, *common, "--episodes", "40")
    assert cont["q"] == whole["q"] and cont["episodes"] == [dict(d, episode=d["episode"] - 20)
                                                            for d in whole["episodes"][20:]]


def test_qtable_init_eight_actions_and_values(tmp_path, capsys):
    p = tmp_path / "q8.npy"
    q = np.zeros((16, 8))
    q[0] = [0.25, -0.5, 1.5, 0, 0, 0, 0, 1.999]
    np.save(p, q)
    out = learn_json(capsys, *THESIS, "--episodes", "1", "--max-steps", "1", "--epsilon-start", "0",
                     "--qtable-init", str(p))
    # 8 columns: --actions 8 is taken from the table. Row 0 at F = 14: 0.25 -> 4096, -0.5 -> -8192,
    # 1.5 -> 24576, 1.999 * 16384 = 32751.6 -> 32752. Greedy (e0 = 0), c = 7 (down-left) from (0,0): a bump,
    # and max_steps 1 cuts: m = max Q[0] = 32752, t = (64881 * 32752) >> 16 = 32424,
    # Q[0][7] = 32752 + (6554 * (32424 - 32752)) >> 16 = 32752 + (-2149712 >> 16) = 32752 - 33 = 32719.
    assert out["q"][0] == [4096, -8192, 24576, 0, 0, 0, 0, 32719]
    assert out["episodes"] == [{"episode": 0, "last_tile": "S", "steps": 1, "reward": 0}]


# --- hardware backends ---------------------------------------------------------------------------------------

def _fake_backend(monkeypatch, change=None, cycles=1234):
    def fake(grid, cfg, q_init=None, **options):
        res = learn(grid, cfg, q_init=q_init)
        if change:
            change(res)
        return res, cycles
    monkeypatch.setattr(BACKENDS["amaranth"], "learn", fake)


def test_hardware_backend_equal_to_the_model(monkeypatch, capsys):
    _fake_backend(monkeypatch)
    assert main(THESIS + ["--episodes", "20", "--slippery", "--backend", "amaranth"]) == 0
    out = capsys.readouterr().out
    assert "1234 clock cycles" in out and "equal the reference model" in out
    res = learn_json(capsys, *THESIS, "--episodes", "20", "--backend", "amaranth")
    assert (res["cycles"], res["backend"]) == (1234, "amaranth")


def test_hardware_backend_difference_is_exit_1(monkeypatch, capsys):
    def poke(res):
        res.q[5, 2] += 1
    _fake_backend(monkeypatch, poke)
    assert main(THESIS + ["--episodes", "20", "--slippery", "--backend", "amaranth", "--json"]) == 1
    err = capsys.readouterr().err
    assert "MISMATCH" in err and "state 5, action 2" in err
    assert main(THESIS + ["--episodes", "20", "--backend", "amaranth", "--no-check"]) == 0


def test_first_learn_difference():
    grid = load_map("thesis4x4")
    want = learn(grid, LearnConfig.make(30, slippery=True, grid=grid))

    def copy(**kw):
        d = dict(records=list(want.records), q=want.q.copy(), policy=list(want.policy),
                 saturated=want.saturated, updates=want.updates, steps=want.steps)
        d.update(kw)
        return LearnResult(**d)

    assert first_learn_difference(copy(), want) is None
    recs = list(want.records)
    recs[3] = Record(3, Tile.E, 99, 1)
    q = want.q.copy()
    q[7, 1] = 5
    assert "record 3" in first_learn_difference(copy(records=recs, q=q), want)  # records first
    assert "29 records" in first_learn_difference(copy(records=want.records[:-1]), want)
    assert "state 7, action 1" in first_learn_difference(copy(q=q, saturated=True), want)  # then q
    assert "shape" in first_learn_difference(copy(q=np.zeros((16, 8), dtype=np.int64)), want)
    pol = list(want.policy)
    pol[9] ^= 1
    assert "policy word of state 9" in first_learn_difference(copy(policy=pol, saturated=True), want)
    assert "saturated" in first_learn_difference(copy(saturated=True), want)


def test_backend_registry(monkeypatch):
    assert names("learn") == ("model", "amaranth", "iverilog", "gate", "verilator")
    assert names("inference") == names("learn") and names("eight") == ("model", "amaranth", "iverilog", "verilator")
    assert names("faults") == ("amaranth", "verilator")
    # each backend's learn is its simulator's function, given the run's arguments as they came
    calls = []
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(5, grid=grid)
    monkeypatch.setattr(icarus_backend, "learn_gate", lambda *a, **k: calls.append((a, k)) or ("gate", 7))
    monkeypatch.setattr(amaranth_backend, "learn_amaranth", lambda *a, **k: calls.append((a, k)) or ("amaranth", 8))
    assert BACKENDS["gate"].learn(grid, cfg, netlist="n.v") == ("gate", 7)
    assert BACKENDS["amaranth"].learn(grid, cfg, ready=0.5) == ("amaranth", 8)
    assert calls == [((grid, cfg), {"q_init": None, "netlist": "n.v"}), ((grid, cfg), {"q_init": None, "ready": 0.5})]
    res, cycles = learning.learn_on("model", grid, cfg)
    assert cycles is None and res.records == learn(grid, cfg).records


# --- bad input: exit 2 naming the flag ------------------------------------------------------------------------

BAD = [
    (["--alpha", "0"], "--alpha"), (["--alpha", "1.5"], "--alpha"), (["--alpha", "nan"], "--alpha"),
    (["--alpha", "1e-6"], "--alpha"), (["--alpha", "x"], "--alpha"),
    (["--gamma", "1.5"], "--gamma"), (["--gamma", "-0.5"], "--gamma"),
    (["--epsilon-start", "1.2"], "--epsilon-start"), (["--epsilon-min", "-0.1"], "--epsilon-min"),
    (["--epsilon-decay", "0"], "--epsilon-decay"), (["--epsilon-decay", "1.1"], "--epsilon-decay"),
    (["--q-bits", "1"], "--q-bits"), (["--q-bits", "33"], "--q-bits"),
    (["--q-frac", "16"], "--q-frac"), (["--q-bits", "8", "--q-frac", "8"], "--q-frac"),
    (["--q-frac", "-1"], "--q-frac"),
    (["--q-frac", "14", "--reward-goal", "5"], "--reward-goal"),
    (["--q-frac", "15"], "--rewards thesis"),
    (["--reward-step", "nan"], "--reward-step"), (["--reward-obstacle", "inf"], "--reward-obstacle"),
    (["--rewards", "indoor", "--q-bits", "4"], "--rewards indoor"), (["--rewards", "casino"], "--rewards"),
    (["--episodes", "0"], "--episodes"), (["--episodes", str(2 ** 32)], "--episodes"),
    (["--episodes", "ten"], "--episodes"),
    (["--max-steps", "0"], "--max-steps"), (["--max-steps", str(2 ** 32)], "--max-steps"),
    (["--seed", "0"], "--seed"), (["--seed", str(2 ** 32)], "--seed"),
    (["--episode-bits", "4"], "--episode-bits"), (["--step-bits", "40"], "--step-bits"),
    (["--algo", "dqn"], "--algo"), (["--actions", "5"], "--actions"), (["--backend", "fpga"], "--backend"),
    (["--start", "x"], "--start"), (["--start", "1,1"], "start (1,1)"),
    (["--rows", "-1"], "--rows"),
]


@pytest.mark.parametrize("extra,flag", BAD)
def test_bad_input_exit_2(extra, flag, capsys):
    argv = THESIS + ["--episodes", "100"] + extra if "--episodes" not in extra else THESIS + extra
    code, err = status_and_err(argv, capsys)
    assert code == 2 and flag in err, err
    assert "Traceback" not in err


def test_bad_map_and_out(tmp_path, capsys):
    code, err = status_and_err(["learn", "--map", "nosuchmap", "--episodes", "3"], capsys)
    assert code == 2 and "--map nosuchmap" in err
    code, err = status_and_err(THESIS + ["--episodes", "3", "-o", str(tmp_path) + "/"], capsys)
    assert code == 2 and "-o" in err and "file name" in err
    (tmp_path / "f.txt").write_text("")
    code, err = status_and_err(THESIS + ["--episodes", "3", "-o", str(tmp_path / "f.txt" / "q.npy")], capsys)
    assert code == 2 and "-o" in err and "cannot create" in err


@pytest.mark.parametrize("content,words", [
    (None, ["--qtable-init", "no such file"]),
    (np.zeros((15, 4)), ["--qtable-init", "shape (15, 4)", "(16, 4)"]),
    (np.zeros((16, 3)), ["--qtable-init", "shape (16, 3)"]),
    ("nan", ["--qtable-init", "entry [2, 1]", "nan"]),
    ("big", ["--qtable-init", "entry [4, 3]", "does not fit"]),
    ("text", ["--qtable-init", "not a readable .npy"]),
])
def test_bad_qtable_init(tmp_path, capsys, content, words):
    p = tmp_path / "init.npy"
    if isinstance(content, np.ndarray):
        np.save(p, content)
    elif content in ("nan", "big"):
        q = np.zeros((16, 4))
        q[2, 1] = np.nan if content == "nan" else 0
        q[4, 3] = 2.0 if content == "big" else 0  # 2.0 does not fit 16 bits at F = 14 (-2 .. 1.99994)
        np.save(p, q)
    elif content == "text":
        p.write_text("not an array")
    code, err = status_and_err(THESIS + ["--episodes", "3", "--qtable-init", str(p)], capsys)
    assert code == 2 and all(w in err for w in words + [str(p)]), err


def test_qtable_init_columns_against_actions(tmp_path, capsys):
    p = tmp_path / "q4.npy"
    np.save(p, np.zeros((16, 4)))
    code, err = status_and_err(THESIS + ["--episodes", "3", "--actions", "8", "--qtable-init", str(p)], capsys)
    assert code == 2 and "--qtable-init" in err and "(16, 8)" in err


def test_no_traceback_from_the_console():
    p = subprocess.run([sys.executable, "-m", "qaccel.cli", "learn", "--map", "thesis4x4", "--episodes", "5",
                        "--alpha", "2"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--alpha 2.0: expected" in p.stderr and "Traceback" not in p.stderr
