"""The pipelined learner's single-port form (gateware/learn/pipelined.py with ``single_port=True``, the Q
table as iCE40 SPRAM has it: one address for the read and the write; docs/spec.md 9.9) against the
fixed-point models: exact mode against sw/learn.py, lagged against sw/lagged.py.

Every run (:func:`pipelined_timing.check_run`) compares the records, the final table, the policy
words, the saturation flag, the writes with the model's updates in step order and the steps with the
model's trace, and the cycles and stalls with :func:`pipelined_timing.expected_cycles`, whose
single-port rule -- the cycle after a write is a *port cycle*: no step, lagged nothing moves, exact
P1 waits unless its m needs no row -- is stepped there from the model's trace. A lagged run on an
open map has a count worked out by hand below. A design that takes a step in a port cycle reads a
row that is not the landing cell's, and the comparison with the model fails (the last test shows it).
"""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.learn.pipelined import PipelinedLearner
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, random_map
from qaccel.runs.learning import first_learn_difference
from qaccel.tiles import Tile
from sw.lagged import learn_lagged

from pipelined_timing import check_run, expected_cycles


@pytest.mark.parametrize("name,lag", [("thesis4x4", 0), ("thesis4x4", 5), ("indoor11x11", 0), ("indoor11x11", 3)])
def test_preset_maps_equal_the_model(name, lag):
    """The thesis map and indoor11x11 (walls), exact and lagged: equal to the model, slower than the
    two-port form (:func:`pipelined_timing.expected_cycles` without ``single_port``: every run here
    writes)."""
    grid = load_map(name)
    cfg = LearnConfig.make(30, 40, seed=5, grid=grid)
    _, _, cycles, _, _, _ = check_run(grid, cfg, lag, single_port=True)
    trace = []
    learn_lagged(grid, cfg, lag=lag, trace=trace)
    assert cycles > expected_cycles(grid, cfg, trace, lag)[0]


@pytest.mark.parametrize("lag", [3, 5])
def test_lagged_open_map_cycles_by_hand(lag):
    """Lagged on the thesis map, a run in which the two-port form has no stall (cycles = N + S + 3):
    steps 1 .. S write nothing (PS is empty) and are taken in cycles 1 .. S; every later step writes,
    so a port cycle follows it and step k > S is taken in cycle 2k - S - 1 (an episode's first step
    too: the end is decided in the port cycle). The last end is decided in cycle 2N - S (a port
    cycle); the flush writes S entries, one every two cycles (each write's port cycle holds it), the
    last in cycle 2N + S - 1; the pipeline is empty in the next cycle and done is 1 in 2N + S + 1."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(30, 40, seed=5, grid=grid)
    _, _, two_port, two_stalls, _, steps = check_run(grid, cfg, lag)
    n = len(steps)
    assert n > lag and two_stalls == 0 and two_port == n + lag + 3
    _, _, cycles, stalls, _, sp_steps = check_run(grid, cfg, lag, single_port=True)
    assert cycles == 2 * n + lag + 1
    assert [c.step for c in sp_steps] == [c.step for c in steps]
    assert stalls == n - lag - 1                   # a port cycle before each step after step S + 1


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(1, 2**32 - 1), rows=st.integers(1, 6), cols=st.integers(2, 6), lag=st.sampled_from([0, 3, 5]),
       n_actions=st.sampled_from([4, 8]), slippery=st.booleans(), alpha=st.integers(1, 65535),
       gamma=st.integers(0, 65535), max_steps=st.integers(1, 12), q_bits=st.integers(6, 16),
       density=st.sampled_from([0.0, 0.2, 0.4]), walls=st.booleans())
def test_random_maps(seed, rows, cols, lag, n_actions, slippery, alpha, gamma, max_steps, q_bits, density, walls):
    """Random maps (with walls or obstacles), actions, slip, alpha, gamma, W and a random starting
    table, exact and lagged."""
    rng = np.random.default_rng(seed % 1000)
    grid = random_map(rows, cols, rng, density, obstacle=Tile.W if walls else Tile.O)
    cfg = LearnConfig.make(12, max_steps, seed=seed, slippery=slippery, n_actions=n_actions, q_bits=q_bits,
                           grid=grid, epsilon_decay=0.8)
    cfg = LearnConfig(**{**cfg.as_dict(), "alpha_q": alpha, "gamma_q": gamma})
    lo, hi = q_range(q_bits)
    check_run(grid, cfg, lag, rng.integers(lo // 2, hi // 2 + 1, size=(grid.n_states, n_actions)), single_port=True)


class NoPortCycle(PipelinedLearner):
    """A mutation: the single-port form that still takes a step in a port cycle (its ``row_ok`` held
    at 1), so a step may use the row the write cycle read (the written address's)."""

    def _registers(self, m, e):
        super()._registers(m, e)
        e.row_ok = 1


def test_a_step_in_a_port_cycle_is_caught(monkeypatch):
    """The mutation differs from the model on a lagged run of the thesis map."""
    import qaccel.backends.amaranth.pipelined_learner as backend
    from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth

    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(30, 40, seed=5, grid=grid)
    monkeypatch.setattr(backend, "PipelinedLearner", NoPortCycle)
    got, _ = learn_pipelined_amaranth(grid, cfg, lag=3, single_port=True)
    assert first_learn_difference(got, learn_lagged(grid, cfg, lag=3)) is not None


@pytest.mark.parametrize("backend", ["iverilog", "verilator"])
def test_icarus_and_verilator_run_the_single_port_form(backend):
    """The single-port form's Verilog under Icarus (the design with its memories inline) and Verilator
    (an empty design, the map and a random table written through the host ports): the same run as the
    model's and the same cycles as the Amaranth simulation's, exact and lagged, on a wall map."""
    from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog
    from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
    from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
    from pipelined_timing import assert_same_run

    rng = np.random.default_rng(11)
    grid = random_map(5, 6, rng, 0.3, obstacle=Tile.W)
    cfg = LearnConfig.make(20, 30, seed=3, slippery=True, grid=grid, epsilon_decay=0.9)
    q0 = rng.integers(-200, 200, size=(grid.n_states, 4))
    for lag in (0, 3):
        want = learn_lagged(grid, cfg, q0, lag=lag)
        _, cycles = learn_pipelined_amaranth(grid, cfg, q0, lag=lag, single_port=True)
        if backend == "iverilog":
            got = learn_pipelined_iverilog(grid, cfg, q0, lag=lag, single_port=True)
        else:
            got = learn_pipelined_verilator(grid, cfg, q0, lag=lag, load=True, single_port=True)
        assert_same_run(*got, (want, cycles))


def test_cli_single_port(capsys):
    """``qaccel learn --learner pipelined --single-port --lag 3 --json`` on Verilator: the model's table
    and episodes (the command's own check passes, exit 0), ``"single_port": true``, and the cycles of
    the Amaranth simulation of the same form (more than the two-port form's)."""
    from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
    from qaccel.cli import main

    argv = ["learn", "--map", "thesis4x4", "--episodes", "20", "--max-steps", "30", "--seed", "4", "--slippery",
            "--learner", "pipelined", "--lag", "3", "--json"]
    assert main(argv + ["--single-port", "--backend", "verilator"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert main(argv + ["--backend", "model"]) == 0
    want = json.loads(capsys.readouterr().out)
    assert got["single_port"] is True and "single_port" not in want
    assert got["q"] == want["q"] and got["episodes"] == want["episodes"]
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(20, 30, seed=4, slippery=True, grid=grid)
    assert got["cycles"] == learn_pipelined_amaranth(grid, cfg, lag=3, single_port=True)[1]
    assert got["cycles"] > learn_pipelined_amaranth(grid, cfg, lag=3)[1]


@pytest.mark.parametrize("extra,needle", [
    (["--backend", "amaranth", "--learner", "classic"], "--single-port: a form of the pipelined learner"),
    (["--backend", "amaranth", "--learner", "pipelined", "--agents", "8"], "give --learner pipelined and --agents 1"),
    (["--learner", "pipelined"], "--single-port with --backend model: a form of the learner's design (docs/spec.md "
                                 "9.9); give --backend amaranth, iverilog, verilator or gate"),
])
def test_cli_single_port_refusals_exit_2(extra, needle, capsys):
    from qaccel.cli import main

    assert main(["learn", "--map", "thesis4x4", "--episodes", "2", "--single-port", *extra]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
