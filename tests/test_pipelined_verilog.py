"""The pipelined learner's Verilog under Icarus and Verilator (qaccel/backends/iverilog/pipelined_learner.py,
qaccel/backends/verilator/pipelined_learner.py): records, table, policy words and saturation flag equal
to the lagged model (sw/lagged.py, lag 0 = section 9.2), and the cycle count equal to the amaranth
driver's, exact and lagged; Verilator with the images written through the host ports on a 64 x 64 map.

Every Verilator test shares one cache folder, so each design is compiled once per session."""

import numpy as np
import pytest

from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog, pipelined_plusargs
from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, random_map
from qaccel.runs.learning import first_learn_difference
from sw.lagged import learn_lagged


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache")


def thesis_case():
    grid = load_map("thesis4x4")
    return grid, LearnConfig.make(300, 100, slippery=True, seed=7), None


def random_case():
    """A random 5 x 6 map, 8 actions, W = 12 (96-bit rows), a nonzero starting table."""
    rng = np.random.default_rng(11)
    grid = random_map(5, 6, rng, 0.2)
    cfg = LearnConfig.make(80, 40, n_actions=8, q_bits=12, slippery=True, seed=5, grid=grid, epsilon_decay=0.95)
    lo, hi = q_range(cfg.q_bits)
    return grid, cfg, rng.integers(lo // 2, hi // 2 + 1, size=(grid.n_states, 8))


@pytest.fixture(scope="module")
def amaranth_cycles():
    """The amaranth driver's cycles of each (case, lag), computed once."""
    return {(case.__name__, lag): learn_pipelined_amaranth(*case(), lag=lag)[1]
            for case in (thesis_case, random_case) for lag in (0, 3, 5)}


def check(got, cycles, grid, cfg, q_init, lag, want_cycles):
    want = learn_lagged(grid, cfg, q_init, lag)
    assert first_learn_difference(got, want) is None, first_learn_difference(got, want)
    assert got.steps == got.updates == want.steps
    assert cycles == want_cycles
    if lag:   # docs/spec.md 9.9: lagged, nothing waits on the table (1-step episodes may wait a threshold)
        assert cycles >= want.steps + lag + 3


@pytest.mark.parametrize("case", [thesis_case, random_case])
@pytest.mark.parametrize("lag", [0, 3, 5])
def test_iverilog_equals_model_and_amaranth(case, lag, amaranth_cycles, tmp_path):
    grid, cfg, q_init = case()
    got, cycles = learn_pipelined_iverilog(grid, cfg, q_init, lag=lag, workdir=tmp_path)
    check(got, cycles, grid, cfg, q_init, lag, amaranth_cycles[case.__name__, lag])
    assert (tmp_path / "tb_plearner.v").is_file() and (tmp_path / "rtl.run.log").is_file()


def test_iverilog_load_through_the_ports(amaranth_cycles):
    """``load`` writes the same images over the inline ones: the same run."""
    grid, cfg, q_init = random_case()
    got, cycles = learn_pipelined_iverilog(grid, cfg, q_init, lag=3, load=True)
    check(got, cycles, grid, cfg, q_init, 3, amaranth_cycles["random_case", 3])


@pytest.mark.parametrize("lag", [0, 3])
def test_verilator_inline_equals_model_and_amaranth(lag, amaranth_cycles, cache):
    grid, cfg, q_init = thesis_case()
    got, cycles = learn_pipelined_verilator(grid, cfg, q_init, lag=lag, cache=cache)
    check(got, cycles, grid, cfg, q_init, lag, amaranth_cycles["thesis_case", lag])


@pytest.mark.parametrize("lag", [0, 3, 5])
def test_verilator_loaded_equals_model_and_amaranth(lag, amaranth_cycles, cache):
    grid, cfg, q_init = random_case()
    got, cycles = learn_pipelined_verilator(grid, cfg, q_init, lag=lag, load=True, cache=cache)
    check(got, cycles, grid, cfg, q_init, lag, amaranth_cycles["random_case", lag])


def test_verilator_loaded_64x64(cache):
    """A 64 x 64 map and a nonzero table written through the host ports into the empty design: the
    model's results in both modes; lagged, cycles = steps + 6, exact at least that (docs/spec.md 9.9)."""
    rng = np.random.default_rng(2)
    grid = random_map(64, 64, rng, 0.1)
    cfg = LearnConfig.make(6, 300, seed=9, grid=grid, epsilon_decay=0.9)
    lo, hi = q_range(cfg.q_bits)
    q_init = rng.integers(lo // 8, hi // 8 + 1, size=(grid.n_states, 4))
    results = {}
    for lag in (0, 3):
        got, cycles = learn_pipelined_verilator(grid, cfg, q_init, lag=lag, load=True, cache=cache)
        want = learn_lagged(grid, cfg, q_init, lag)
        assert first_learn_difference(got, want) is None, first_learn_difference(got, want)
        results[lag] = (got.steps, cycles)
    assert results[3][1] == results[3][0] + 6
    assert results[0][1] >= results[0][0] + 6       # exact: stalls, never fewer cycles than lagged


def test_plusargs_carry_the_lag_and_unsigned_rewards():
    grid, cfg, _ = thesis_case()
    cfg = LearnConfig(**{**cfg.as_dict(), "r_obstacle": -3})
    args = pipelined_plusargs(grid, cfg, 3, load=True)
    assert "+lagged=1" in args and "+load" in args and f"+r_obstacle={(1 << cfg.q_bits) - 3}" in args
    assert "+lagged=0" in pipelined_plusargs(grid, cfg, 0)


def test_other_lags_are_refused():
    grid, cfg, _ = thesis_case()
    for run in (learn_pipelined_iverilog, learn_pipelined_verilator):
        with pytest.raises(ValueError, match="lag 0 or 3 or 5"):
            run(grid, cfg, lag=2)
