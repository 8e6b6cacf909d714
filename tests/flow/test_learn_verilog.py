"""The learner's generated Verilog under Icarus equals the fixed-point model (records, table,
policy memory, saturation), with its memories initialised inline and loaded through the host ports."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.backends.iverilog.learner import learn_gate, learn_iverilog, learner_netlist
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map, parse_map, random_map
from sw.learn import learn


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_thesis_run_equals_model(algo, tmp_path):
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(300, 100, algo=algo, slippery=True, seed=7)
    want = learn(grid, cfg)
    got, cycles = learn_iverilog(grid, cfg, workdir=tmp_path)
    assert first_learn_difference(got, want) is None
    assert cycles >= want.steps + 16 + 1


@settings(max_examples=6)
@given(rows=st.integers(2, 5), cols=st.integers(1, 5), n=st.sampled_from([4, 8]),
       algo=st.sampled_from(["q", "sarsa"]), map_seed=st.integers(0, 2**32 - 1),
       max_steps=st.integers(1, 12), q_bits=st.integers(4, 12), seed=st.integers(1, 2**32 - 1),
       load=st.booleans())
def test_random_runs_equal_model(rows, cols, n, algo, map_seed, max_steps, q_bits, seed, load):
    rng = np.random.default_rng(map_seed)
    grid = random_map(rows, cols, rng, 0.25)
    lo, hi = q_range(q_bits)
    r = rng.integers(lo, hi + 1, size=3)
    cfg = LearnConfig(algo=algo, episodes=15, max_steps=max_steps, n_actions=n, q_bits=q_bits,
                      q_frac=q_bits - 2, alpha_q=int(rng.integers(1, 65536)), gamma_q=int(rng.integers(0, 65536)),
                      eps0=40000, eps_min=2000, decay_q=60000, r_step=int(r[0]), r_obstacle=int(r[1]),
                      r_goal=int(r[2]), seed=seed, slippery=True)
    q_init = rng.integers(lo, hi + 1, size=(grid.n_states, n))
    got, _ = learn_iverilog(grid, cfg, q_init, load=load)
    assert first_learn_difference(got, learn(grid, cfg, q_init)) is None


def test_gate_level_learner_equals_model(tmp_path):
    """The learner's OSU018 netlist (a small learner: 2x3 grid, W = 6, so synthesis takes seconds)
    under Icarus with the cell models, memories loaded through the host ports, equals the model."""
    grid = parse_map("STO\nTTE")
    base = LearnConfig.make(20, 12, q_bits=6, slippery=True, seed=3, grid=grid, episode_bits=5, step_bits=4)
    netlist = learner_netlist(grid, base, tmp_path / "synth")
    for algo in ("q", "sarsa"):
        cfg = LearnConfig(**{**base.as_dict(), "algo": algo})
        got, cycles = learn_gate(grid, cfg, netlist=netlist, workdir=tmp_path / algo)
        want = learn(grid, cfg)
        assert first_learn_difference(got, want) is None
        assert cycles >= want.steps + 8 + 1
