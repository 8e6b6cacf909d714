"""The eight-learner top (docs/spec.md section 9.7) on Verilator and Icarus and through ``qaccel synth
--learn --agents 8``: both simulators' records and banks equal eight model runs and each other's,
and the amaranth simulation's cycle count; the synthesis report names the top and its metrics are
consistent with it."""

import json

import numpy as np
import pytest

from qaccel.cli import main
from qaccel.runs.eight import first_agents_difference
from qaccel.backends.iverilog.eight import learn_eight_iverilog
from qaccel.backends.verilator.eight import learn_eight_verilator
from qaccel.backends.amaranth.eight import learn_eight_amaranth
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, random_map
from sw.learn import learn_eight


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache-eight")


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_verilator_equals_the_model_on_the_thesis_map(cache, tmp_path, algo):
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(1000, slippery=True, grid=grid, seed=3, algo=algo)
    got, cycles = learn_eight_verilator(grid, cfg, workdir=tmp_path, cache=cache)
    want = learn_eight(grid, cfg, 8)
    assert first_agents_difference(got, want) is None
    if algo == "q":
        assert cycles == max(8 * w.steps + k for k, w in enumerate(want)) + 4
    else:   # SARSA's bubbles (docs/spec.md 9.7) only add passes
        assert max(8 * w.steps + k for k, w in enumerate(want)) + 3 < cycles


@pytest.mark.parametrize("n_actions, seed", [(4, 1), (8, 2)])
def test_verilator_and_amaranth_agree_cycle_for_cycle(cache, n_actions, seed):
    rng = np.random.default_rng(seed)
    grid = random_map(5, 3, rng, 0.2)
    cfg = LearnConfig.make(8, 25, slippery=True, grid=grid, seed=seed, n_actions=n_actions, rewards="warehouse")
    q_init = rng.integers(-200, 200, size=(grid.n_states, n_actions))
    vl, vl_cycles = learn_eight_verilator(grid, cfg, q_init, cache=cache)
    am, am_cycles = learn_eight_amaranth(grid, cfg, q_init)
    assert first_agents_difference(vl, learn_eight(grid, cfg, 8, q_init)) is None
    assert first_agents_difference(am, vl) is None and vl_cycles == am_cycles


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_icarus_equals_the_model_and_verilator(cache, tmp_path, algo):
    """Icarus, the second simulator: the same records, banks and cycles as Verilator and the model."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(60, slippery=True, grid=grid, seed=5, algo=algo)
    iv, iv_cycles = learn_eight_iverilog(grid, cfg, workdir=tmp_path)
    vl, vl_cycles = learn_eight_verilator(grid, cfg, cache=cache)
    assert first_agents_difference(iv, learn_eight(grid, cfg, 8)) is None
    assert first_agents_difference(iv, vl) is None and iv_cycles == vl_cycles


def test_learn_command_on_verilator(cache, capsys, monkeypatch):
    monkeypatch.setenv("QACCEL_VERILATOR_CACHE", str(cache))
    assert main(["learn", "--map", "thesis4x4", "--episodes", "50", "--slippery", "--agents", "8",
                 "--backend", "verilator"]) == 0
    out = capsys.readouterr().out
    assert "records and Q-tables of all 8 runs equal the reference model" in out
    assert out.count("run ") >= 8 and "updates per cycle" in out


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_queues_on_both_simulators_equal_the_model_and_amaranth(cache, tmp_path, algo):
    """More runs than learners (docs/spec.md 9.7): Verilator and Icarus give every run's records and
    drained table as the model does, in the cycles of the amaranth simulation."""
    rng = np.random.default_rng(4)
    grid = random_map(3, 5, rng, 0.25)
    cfg = LearnConfig.make(6, 20, slippery=True, grid=grid, seed=9, algo=algo, n_actions=8)
    want = learn_eight(grid, cfg, 8, runs=19)
    vl, vl_cycles = learn_eight_verilator(grid, cfg, cache=cache, runs=19)
    iv, iv_cycles = learn_eight_iverilog(grid, cfg, workdir=tmp_path, runs=19)
    am, am_cycles = learn_eight_amaranth(grid, cfg, runs=19)
    assert first_agents_difference(vl, want) is None and first_agents_difference(iv, want) is None
    assert first_agents_difference(am, want) is None and vl_cycles == iv_cycles == am_cycles


def test_learn_runs_command_on_verilator_writes_every_table(cache, capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("QACCEL_VERILATOR_CACHE", str(cache))
    out = tmp_path / "q.npy"
    assert main(["learn", "--map", "thesis4x4", "--episodes", "40", "--slippery", "--agents", "8", "--runs", "12",
                 "--backend", "verilator", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "records and Q-tables of all 12 runs equal the reference model" in text
    want = learn_eight(load_map("thesis4x4"), LearnConfig.make(40, slippery=True, grid=load_map("thesis4x4")), 8,
                        runs=12)
    tables = np.load(tmp_path / "q.agents.npy")
    assert tables.shape == (12, 16, 4) and (tables * 2 ** 14 == np.array([w.q for w in want])).all()


def test_synth_eight_learners(tmp_path, capsys):
    """The smallest case (2x2, W = 4): eight_top's report and metrics."""
    (tmp_path / "tiny.txt").write_text("SF\nHG\n")
    out = tmp_path / "s"
    assert main(["synth", "--learn", "--agents", "8", "--map", str(tmp_path / "tiny.txt"), "--q-bits", "4",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "eight_top" in text and "Fmax" in text
    rep = json.loads((out / "report.json").read_text())
    assert rep["design"]["name"] == "eight_top"
    assert rep["asic"]["total_flip_flops"] >= 8 * 4 * 4 * 4       # eight banks of 4 cells x 4 actions x W
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__learn__agents"] == 8
    assert metrics["qaccel__learn__fmax__mhz"] == rep["timing"]["fmax_mhz"] > 0
    assert metrics["design__instance__area"] == rep["asic"]["total_um2"]
    assert "eight-learner top" in (out / "report.md").read_text()


def test_model_runs_shared_among_processes_are_the_model_runs():
    """The flow's long jobs split their model runs among processes (qaccel.runs.eight.ModelRuns): the
    same runs, in run order, as one process makes them."""
    from qaccel.runs.eight import ModelRuns
    from qaccel.runs.learning import first_learn_difference
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(40, slippery=True, grid=grid, seed=7)
    got = ModelRuns(grid, cfg, runs=11, jobs=3).result()
    want = learn_eight(grid, cfg, 8, runs=11)
    assert [r.records[0].agent for r in got] == list(range(11))
    assert all(first_learn_difference(g, w) is None for g, w in zip(got, want))
