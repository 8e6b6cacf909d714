"""The fault campaign (docs/spec.md section 10.4) and the coded designs on the Verilog backends.

- Verilator and Amaranth, given the same upsets, give the same records and status for every run.
- ``qaccel faults``: SECDED corrects every single flip it sees and detects every double one, never
  silent; with no code the silent runs are counted; parity never misses a single flip; counts add
  up; a broken decoder is caught (``unexpected``, exit 1); bad input exits 2 naming the flag.
- The coded designs under Icarus and Verilator give the model's records (and the learner's table),
  and their Verilog is lint-clean.
No tool is skipped when missing (as in CI)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from gateware.ecc.code import EccDecoder
from qaccel.backends.registry import BACKENDS
from qaccel.runs import faults as fl
from qaccel.backends.verilator.learner import learn_verilator
from qaccel.backends.iverilog.learner import learn_iverilog
from qaccel.learnconfig import LearnConfig
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map, random_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import RunConfig
from qaccel.backends.verilator.inference import simulate_verilator
from qaccel.backends.iverilog.inference import simulate_iverilog
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tools import run_tool
from qaccel.backends.verilog import lint_argv, write_verilog
from sw.learn import learn
from sw.model import run as model

GRID = load_map("thesis4x4")
Q = from_gymnasium(FIG_3_9_GYM)
IMAGE = pack(GRID, Q)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache")


@pytest.fixture(scope="module")
def qfile(tmp_path_factory):
    path = tmp_path_factory.mktemp("q") / "fig39.npy"
    np.save(path, Q)
    return path


def cli(*args):
    proc = subprocess.run([sys.executable, "-m", "qaccel.cli", *map(str, args)], capture_output=True, text=True)
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.parametrize("arch,ecc,bits", [("thesis", "none", 1), ("thesis", "secded", 2), ("pipelined", "parity", 1),
                                           ("pipelined", "secded", 1)])
def test_verilator_and_amaranth_agree_upset_for_upset(cache, arch, ecc, bits):
    run = RunConfig.make(4, 30, epsilon=6554, slippery=True, arch=arch, ecc=ecc)
    wants = fl.reference(GRID, Q, run, 25)
    ups = fl.plan(IMAGE, run, wants, 25, bits=bits, rate=0.9, seed=7)
    vout = BACKENDS["verilator"].faults(IMAGE, GRID.start, run, ups, cache=cache)
    aout = BACKENDS["amaranth"].faults(IMAGE, GRID.start, run, ups)
    assert vout == aout
    outcomes = {fl.outcome(r, s, w)[0] for (r, s), w in zip(vout, wants)}
    assert len(outcomes) >= 2          # the campaign is not all one outcome


def campaign_json(qfile, *extra):
    rc, out, err = cli("faults", "--map", "thesis4x4", "--qtable", qfile, "--slippery", "--epsilon", 6554,
                       "--json", *extra)
    assert rc in (0, 1), err
    return rc, json.loads(out)


def test_campaign_counts_per_code(qfile):
    rc, sec1 = campaign_json(qfile, "--ecc", "secded", "--upsets", 400)
    assert rc == 0 and sec1["unexpected"] == 0 and sec1["injected"] == 400 and sec1["controls"] == 0
    assert sec1["silent"] == sec1["detected"] == 0
    assert sec1["corrected"] > 0 and sec1["masked"] + sec1["corrected"] == 400
    assert sec1["verdicts"] == {"corrected": 400}          # the code corrects each flipped word
    rc, sec2 = campaign_json(qfile, "--ecc", "secded", "--upsets", 300, "--bits", 2)
    assert rc == 0 and sec2["silent"] == sec2["corrected"] == 0 and sec2["detected"] > 0
    assert sec2["verdicts"] == {"uncorrectable": 300}
    rc, par1 = campaign_json(qfile, "--ecc", "parity", "--upsets", 300)
    assert rc == 0 and par1["silent"] == par1["corrected"] == 0 and par1["detected"] > 0
    rc, none = campaign_json(qfile, "--ecc", "none", "--upsets", 400)
    assert rc == 0 and none["corrected"] == none["detected"] == 0
    assert none["silent"] > 0 and none["masked"] + none["silent"] == 400
    assert none["rates"]["silent"] == none["silent"] / 400
    for c in (sec1, sec2, par1, none):
        assert sum(c[k] for k in fl.OUTCOMES) == c["injected"]
        assert sum(m["injected"] for m in c["by_memory"].values()) == c["injected"]
    # the same seed draws the same upsets, another seed others
    again = campaign_json(qfile, "--ecc", "parity", "--upsets", 300)[1]
    other = campaign_json(qfile, "--ecc", "parity", "--upsets", 300, "--seed", 2)[1]
    assert {k: again[k] for k in fl.OUTCOMES} == {k: par1[k] for k in fl.OUTCOMES}
    assert {k: other[k] for k in fl.OUTCOMES} != {k: par1[k] for k in fl.OUTCOMES}


def test_rate_controls_and_memory_choice(qfile):
    rc, c = campaign_json(qfile, "--ecc", "secded", "--upsets", 60, "--rate", 0)
    assert rc == 0 and c["injected"] == 0 and c["controls"] == 60 and c["unexpected"] == 0
    rc, c = campaign_json(qfile, "--ecc", "parity", "--upsets", 80, "--memory", "env", "--rate", 0.5)
    assert rc == 0 and set(c["by_memory"]) == {"env"} and c["injected"] + c["controls"] == 80
    assert 0 < c["injected"] < 80
    rc, c = campaign_json(qfile, "--ecc", "secded", "--upsets", 50, "--at", 0, "--memory", "policy",
                          "--arch", "pipelined")
    assert rc == 0 and c["silent"] == 0 and set(c["by_memory"]) == {"policy"}


def test_a_decoder_that_does_not_correct_is_caught(monkeypatch):
    """With the decoder's data path broken (no correction), the campaign finds runs the code says must
    be corrected coming out silent: they are counted as unexpected, never as corrected."""
    import gateware.blocks.sram

    class NoFix(EccDecoder):
        def elaborate(self, platform):
            m = super().elaborate(platform)
            m.d.comb += self.data.eq(self.word[:self.k])          # overrides the corrected data
            return m
    monkeypatch.setattr(gateware.blocks.sram, "EccDecoder", NoFix)
    run = RunConfig.make(4, 30, epsilon=6554, slippery=True, ecc="secded")
    c = fl.campaign(GRID, Q, IMAGE, run, 60, backend="amaranth", seed=3)
    assert c.silent > 0 and c.unexpected == c.silent
    assert any("silent" in p and "corrected" in p for p in c.problems)


@pytest.mark.parametrize("args,flag", [
    (("--ecc", "crc", "--upsets", 5), "--ecc"),
    (("--ecc", "secded", "--upsets", 5, "--rate", 1.5), "--rate"),
    (("--ecc", "secded", "--upsets", 5, "--rate", -0.1), "--rate"),
    (("--ecc", "secded", "--upsets", 5, "--memory", "qtable"), "--memory qtable"),
    (("--ecc", "secded", "--upsets", 5, "--memory", "cache"), "--memory cache"),
    (("--ecc", "secded", "--upsets", 5, "--at", 10 ** 6), "--at"),
    (("--ecc", "secded", "--upsets", 0), "--upsets"),
    (("--ecc", "secded", "--upsets", 5, "--bits", 3), "--bits"),
    (("--ecc", "secded", "--upsets", 5, "--episodes", 0), "--episodes"),
    (("--ecc", "secded", "--upsets", 5, "--backend", "iverilog"), "--backend"),
])
def test_bad_input_exits_2_naming_the_flag(qfile, args, flag):
    rc, out, err = cli("faults", "--map", "thesis4x4", "--qtable", qfile, *args)
    assert rc == 2 and flag in err and "Traceback" not in err


def test_ecc_on_model_backend_is_refused(qfile):
    rc, _, err = cli("sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", 2, "--max-steps", 5,
                     "--ecc", "secded")
    assert rc == 2 and "--ecc secded" in err
    rc, _, err = cli("sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", 2, "--max-steps", 5,
                     "--ecc", "hamming", "--backend", "amaranth")
    assert rc == 2 and "--ecc" in err
    rc, _, err = cli("sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", 2, "--max-steps", 5,
                     "--ecc", "parity", "--arch", "pipelined", "--agents", "2", "--backend", "amaranth")
    assert rc == 2 and "--ecc parity: expected none with --agents 2" in err


# --- the coded designs on the Verilog backends ----------------------------------------------------------

@pytest.mark.parametrize("arch", ["thesis", "pipelined"])
@pytest.mark.parametrize("ecc", ["parity", "secded"])
def test_coded_designs_on_icarus_and_verilator(cache, tmp_path, arch, ecc):
    grid = random_map(5, 6, np.random.default_rng(11))
    q = np.random.default_rng(11).normal(size=(grid.n_states, 8))
    image = pack(grid, q)
    run = RunConfig.make(30, 40, epsilon=9000, seed=9, slippery=True, arch=arch, ecc=ecc)
    want = model(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery)
    for fn, opts in ((simulate_iverilog, {"ready_pct": 70}), (simulate_iverilog, {"load": True}),
                     (simulate_verilator, {"cache": cache, "ready_pct": 70}),
                     (simulate_verilator, {"cache": cache, "load": True})):
        status = {}
        records, _ = fn(image, grid.start, run, status=status, **opts)
        assert records == want, (fn.__name__, opts)
        assert status == {"corrected": 0, "detected": 0, "error": 0}
    paths = write_verilog(image, run, tmp_path)
    run_tool(lint_argv(paths["top"].name), tmp_path)        # raises on any warning


@pytest.mark.parametrize("ecc", ["parity", "secded"])
def test_coded_learner_on_icarus_and_verilator(cache, ecc):
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(60, 50, slippery=True, algo="sarsa", ecc=ecc)
    want = learn(grid, cfg)
    for fn, opts in ((learn_iverilog, {}), (learn_verilator, {"cache": cache}),
                     (learn_verilator, {"cache": cache, "load": True})):
        got, _ = fn(grid, cfg, **opts)
        assert first_learn_difference(got, want) is None
        assert got.ecc == {"mode": ecc, "corrected": 0, "detected": 0, "error": 0}


def test_sim_cli_prints_the_ecc_status(qfile):
    rc, out, err = cli("sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", 20, "--max-steps", 100,
                       "--slippery", "--ecc", "secded", "--backend", "verilator", "--json")
    assert rc == 0, err
    obj = json.loads(out)
    assert obj["ecc"] == {"mode": "secded", "corrected": 0, "detected": 0, "error": 0, "marked_episodes": []}
    assert all(r["ecc_error"] == 0 for r in obj["episodes"]) and len(obj["episodes"]) == 20
    rc, out, _ = cli("sim", "--map", "thesis4x4", "--qtable", qfile, "--episodes", 3, "--max-steps", 100,
                     "--ecc", "parity", "--backend", "iverilog")
    assert rc == 0 and "ECC (parity): 0 corrected, 0 uncorrectable uses; error flag 0" in out
