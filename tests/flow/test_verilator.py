"""The verilator backends: the generated Verilog compiled by Verilator gives the model's records
(inference) and the model's records, table, policy and saturation (learning), in the same number
of cycles as Icarus; one build per design, reused from the cache; a missing Verilator is one line.

Every test shares one cache folder, so each design is compiled once per session."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel import tools
from qaccel.backends.verilator import build as vl
from qaccel.errors import UserError
from qaccel.backends.verilator.learner import learn_verilator
from qaccel.backends.iverilog.learner import learn_iverilog
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map, random_map
from qaccel.pack import pack
from qaccel.runconfig import RunConfig
from qaccel.backends.verilator.inference import simulate_verilator
from qaccel.backends.iverilog.inference import simulate_iverilog
from qaccel.backends.base import KINDS
from qaccel.backends.registry import BACKENDS
from qaccel.backends.verilator import backend as verilator_backend
from sw.learn import learn
from sw.model import run as model


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache")


def inference_case(rows, cols, n_actions, seed):
    rng = np.random.default_rng(seed)
    grid = random_map(rows, cols, rng, obstacle_density=0.15)
    a, b = int(rng.integers(rows)), int(rng.integers(cols))
    if grid.tiles[a, b] in (0, 1):
        grid = grid.with_start((a, b))
    return grid, rng.normal(size=(grid.n_states, n_actions))


def test_registered(monkeypatch):
    vb = BACKENDS["verilator"]
    assert all(vb.serves(kind) for kind in KINDS)
    monkeypatch.setattr(verilator_backend, "simulate_verilator", lambda *a, **k: ("inference", a, k))
    monkeypatch.setattr(verilator_backend, "learn_verilator", lambda *a, **k: ("learn", a, k))
    grid = load_map("thesis4x4")
    assert vb.inference(grid, "q", "image", "run", cache="c") == ("inference", ("image", grid.start, "run"), {"cache": "c"})
    cfg = LearnConfig.make(1, 1)
    assert vb.learn(grid, cfg) == ("learn", (grid, cfg), {"q_init": None})


# 8-bit counters throughout, so every example of a geometry runs the same executable.
@pytest.mark.parametrize("rows,cols,n_actions", [(5, 7, 8), (3, 4, 4)])
@settings(max_examples=4)
@given(seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 40), max_steps=st.integers(1, 255),
       epsilon=st.sampled_from([0, 1, 6553, 40000, 65535]), slippery=st.booleans(),
       prng_seed=st.integers(1, 2**32 - 1), ready_pct=st.sampled_from([100, 100, 60, 13]),
       ready_seed=st.integers(1, 2**31 - 1))
def test_inference_equals_model_and_icarus_cycles(cache, tmp_path_factory, rows, cols, n_actions, seed, episodes,
                                                  max_steps, epsilon, slippery, prng_seed, ready_pct, ready_seed):
    grid, q = inference_case(rows, cols, n_actions, seed)
    run = RunConfig.make(episodes, max_steps, epsilon, prng_seed, slippery, episode_bits=8, step_bits=8)
    image = pack(grid, q)
    stall = {"ready_pct": ready_pct, "ready_seed": ready_seed}
    records, cycles = simulate_verilator(image, grid.start, run, load=True, cache=cache, **stall)
    assert records == model(grid, q, episodes, max_steps, epsilon, prng_seed, slippery)
    _, icarus_cycles = simulate_iverilog(image, grid.start, run, workdir=tmp_path_factory.mktemp("iv"), **stall)
    assert cycles == icarus_cycles
    if ready_pct == 100:
        assert cycles == sum(r.steps for r in records) + 2


def test_stalling_consumer_inline_memories(cache, tmp_path, thesis_q):
    """The image's own qaccel_top.v (memories inline, no load), a consumer ready 35% of the time."""
    grid = load_map("thesis4x4")
    run = RunConfig.make(150, 4, epsilon=3000, seed=9, slippery=True)  # short episodes: records come fast
    image = pack(grid, thesis_q)
    records, cycles = simulate_verilator(image, grid.start, run, cache=cache, ready_pct=35, ready_seed=77,
                                         workdir=tmp_path)
    want = model(grid, thesis_q, 150, 4, 3000, 9, True)
    assert records == want
    assert cycles > sum(r.steps for r in want) + 2  # the stalls cost cycles
    assert cycles == simulate_iverilog(image, grid.start, run, ready_pct=35, ready_seed=77)[1]
    assert (tmp_path / "qaccel_top.v").is_file() and (tmp_path / "verilator.run.log").is_file()


def test_cli_sim_and_learn(cache, tmp_path, capsys, monkeypatch, thesis_q):
    from qaccel.cli import main
    monkeypatch.setenv(vl.CACHE_ENV, str(cache))
    qf = tmp_path / "q.npy"
    np.save(qf, thesis_q)
    args = ["sim", "--map", "thesis4x4", "--qtable", str(qf), "--episodes", "150", "--max-steps", "100",
            "--slippery", "--seed", "9", "--epsilon", "3000", "--json"]
    assert main(args + ["--backend", "verilator"]) == 0
    hw = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    sw = json.loads(capsys.readouterr().out)
    assert hw["episodes"] == sw["episodes"] and hw["backend"] == "verilator"
    assert hw["cycles"] == sum(r["steps"] for r in sw["episodes"]) + 2

    args = ["learn", "--map", "thesis4x4", "--episodes", "200", "--slippery", "--seed", "5", "--json"]
    cfg = LearnConfig.make(200, 100, slippery=True, seed=5)
    assert main(args) == 0
    sw = json.loads(capsys.readouterr().out)
    # no --learner: the pipelined learner (docs/spec.md 9.9), the run's cycles those of its Icarus run
    for learner, cycles in ((None, learn_pipelined_iverilog), ("classic", learn_iverilog)):
        named = [] if learner is None else ["--learner", learner]
        assert main(args + ["--backend", "verilator"] + named) == 0  # exit 1 on any difference from the model
        hw = json.loads(capsys.readouterr().out)
        assert {k: v for k, v in hw.items() if k not in ("cycles", "backend", "learner", "lag")} == \
               {k: v for k, v in sw.items() if k not in ("cycles", "backend")}
        assert hw.get("learner", "classic") == (learner or "pipelined")
        assert hw["cycles"] == cycles(load_map("thesis4x4"), cfg)[1]


# One geometry, W and counter widths: one executable for every map, table and algorithm.
@pytest.mark.parametrize("algo", ["q", "sarsa"])
@settings(max_examples=3)
@given(map_seed=st.integers(0, 2**32 - 1), max_steps=st.integers(1, 30), seed=st.integers(1, 2**32 - 1),
       slippery=st.booleans())
def test_learner_equals_model_and_icarus_cycles(cache, algo, map_seed, max_steps, seed, slippery):
    rng = np.random.default_rng(map_seed)
    grid = random_map(3, 4, rng, 0.25)
    q_bits = 10
    lo, hi = q_range(q_bits)
    r = rng.integers(lo, hi + 1, size=3)
    cfg = LearnConfig(algo=algo, episodes=25, max_steps=max_steps, n_actions=4, q_bits=q_bits, q_frac=q_bits - 2,
                      alpha_q=int(rng.integers(1, 65536)), gamma_q=int(rng.integers(0, 65536)), eps0=40000,
                      eps_min=2000, decay_q=60000, r_step=int(r[0]), r_obstacle=int(r[1]), r_goal=int(r[2]),
                      seed=seed, slippery=slippery)
    q_init = rng.integers(lo, hi + 1, size=(grid.n_states, 4))  # written through the host ports
    got, cycles = learn_verilator(grid, cfg, q_init, load=True, cache=cache)
    assert first_learn_difference(got, learn(grid, cfg, q_init)) is None
    assert cycles == learn_iverilog(grid, cfg, q_init)[1]


def test_wide_ports(cache):
    """Ports wider than 64 bits (Verilator's VlWide): 32-bit counters make a 67-bit record, and an
    8-action learner with W = 12 has 96-bit Q rows, written and read back through the host ports."""
    rng = np.random.default_rng(3)
    grid = random_map(3, 2, rng, 0.2)
    cfg = LearnConfig.make(40, 20, n_actions=8, q_bits=12, slippery=True, seed=11, grid=grid, episode_bits=32,
                           step_bits=32)
    lo, hi = q_range(12)
    q_init = rng.integers(lo, hi + 1, size=(grid.n_states, 8))
    got, cycles = learn_verilator(grid, cfg, q_init, load=True, cache=cache)
    assert first_learn_difference(got, learn(grid, cfg, q_init)) is None
    assert cycles == learn_iverilog(grid, cfg, q_init)[1]
    q = rng.normal(size=(grid.n_states, 8))
    run = RunConfig.make(30, 20, epsilon=20000, seed=5, slippery=True, episode_bits=32, step_bits=32)
    records, cycles = simulate_verilator(pack(grid, q), grid.start, run, load=True, cache=cache, ready_pct=50)
    assert records == model(grid, q, 30, 20, 20000, 5, True)
    assert cycles == simulate_iverilog(pack(grid, q), grid.start, run, ready_pct=50)[1]


def test_one_build_per_design(cache, monkeypatch):
    """A second run of the same design (another map and run) invokes neither Verilator nor make."""
    calls = []
    real = vl.run_tool

    def counting(argv, *args, **kwargs):
        calls.append(str(argv[0]))
        return real(argv, *args, **kwargs)

    monkeypatch.setattr(vl, "run_tool", counting)
    before = set(cache.iterdir())
    grid_a, q_a = inference_case(2, 3, 4, 1)
    grid_b, q_b = inference_case(2, 3, 4, 2)
    run_a, run_b = RunConfig.make(5, 20, seed=3, slippery=True), RunConfig.make(9, 30, epsilon=9000, seed=4)
    rec_a, _ = simulate_verilator(pack(grid_a, q_a), grid_a.start, run_a, load=True, cache=cache)
    built = [c for c in calls if c in ("verilator", "make")]
    assert built == ["verilator", "make"]  # a geometry no other test uses: built here
    folders = sorted(set(cache.iterdir()) - before)
    assert len(folders) == 1 and (folders[0] / vl.MARKER).is_file()
    marker = json.loads((folders[0] / vl.MARKER).read_text())
    assert marker["top"] == "qaccel_top" and marker["seconds"] > 0
    stamp = (folders[0] / vl.BINARY).stat().st_mtime_ns

    calls.clear()
    rec_b, _ = simulate_verilator(pack(grid_b, q_b), grid_b.start, run_b, load=True, cache=cache)
    assert [c for c in calls if c in ("verilator", "make")] == []
    assert calls and calls[-1] == str(folders[0] / vl.BINARY)  # the cached executable ran
    assert (folders[0] / vl.BINARY).stat().st_mtime_ns == stamp
    assert rec_a == model(grid_a, q_a, 5, 20, 0, 3, True) and rec_b == model(grid_b, q_b, 9, 30, 9000, 4, False)
    assert set(cache.iterdir()) - before == set(folders)
    # The runtime objects of the session's first build were kept for the next designs.
    assert list(cache.glob("runtime-*/verilated.o"))


def test_missing_verilator_names_its_package(tmp_path, monkeypatch, thesis_q):
    grid = load_map("thesis4x4")
    image, run = pack(grid, thesis_q), RunConfig.make(3, 10)
    monkeypatch.setenv("PATH", str(tmp_path))  # (the tools are not beside the venv's Python either)
    with pytest.raises(UserError, match=r"verilator.*Debian package verilator \(apt-get install verilator\)"):
        simulate_verilator(image, grid.start, run, cache=tmp_path / "empty")
    with pytest.raises(UserError, match=r"apt-get install verilator"):
        learn_verilator(grid, LearnConfig.make(3, 10), cache=tmp_path / "empty")
    for tool, package in (("make", "make"), ("g++", "g\\+\\+")):
        with pytest.raises(UserError, match=rf"Debian package {package} "):
            tools.require(tool)
