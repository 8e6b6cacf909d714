"""Double Q-learning on the chip (docs/spec.md 9.10): the model by hand, DoubleQLearner against the
model on amaranth, Icarus and Verilator, the cycle count, the CLI JSON and the refusals."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.backends.amaranth.double import learn_double_amaranth
from qaccel.backends.iverilog.double import learn_double_iverilog
from qaccel.backends.verilator.double import learn_double_verilator
from qaccel.cli import main
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, parse_map, random_map
from qaccel.record import Record
from qaccel.runs.compare import first_learn_difference
from qaccel.tiles import Tile
from sw.double import learn_double
from sw.learn import learn

#: Two greedy one-step episodes in a one-column corridor: left (0) and right (1) bump at the start.
CORRIDOR = "S\nT\nE"


def corridor_config(episodes=2):
    """Warehouse rewards (R_T = R_W = -1 = -128 at F = 7), greedy (epsilon 0), one step per episode."""
    return LearnConfig.make(episodes, 1, algo="double", rewards="warehouse", epsilon_start=0, epsilon_min=0)


def test_the_first_two_updates_by_hand():
    """Seed 1: r1 = xorshift32(1) = 0x42021 = 270369, bit 18 is 1 (270369 >= 2^18 = 262144, < 2^19): QB is
    updated; r2 = 67634689 = 0x4080801, bit 18 is 0: QA.
    Step 1: sums all 0, c = 0 (left), a bump: QB[0][0] = (6554 * (-128 - 0)) >> 16 = floor(-12.8) = -13.
    Step 2: sums [-13, 0, 0, 0], c = 1 (right), a bump, s' = 0: A = QA, argmax QA[0] = 0 (all zero, lowest
    code), m = QB[0][0] = -13 (not max QB[0] = 0); t = -128 + ((64881 * -13) >> 16) = -128 - 13 = -141;
    QA[0][1] = (6554 * -141) >> 16 = floor(-14.1) = -15."""
    assert (270369 >> 18) & 1 == 1 and (67634689 >> 18) & 1 == 0
    grid = parse_map(CORRIDOR)
    cfg = corridor_config()
    assert (cfg.r_step, cfg.r_wall, cfg.alpha_q, cfg.gamma_q) == (-128, -128, 6554, 64881)
    res = learn_double(grid, cfg)
    qa, qb = np.zeros((3, 4), dtype=np.int64), np.zeros((3, 4), dtype=np.int64)
    qb[0, 0], qa[0, 1] = -13, -15
    assert (res.q_a == qa).all() and (res.q_b == qb).all()
    assert res.q[0].tolist() == [-7, -8, 0, 0]            # (QA + QB) >> 1, floor
    assert res.policy[0] == 2 << cfg.q_bits                # sums [-13, -15, 0, 0]: argmax 2, value 0 >> 1
    assert res.records == [Record.of(0, Tile.S, 1), Record.of(1, Tile.S, 1)]
    got, cycles = learn_double_amaranth(grid, cfg)
    assert first_learn_difference(got, res) is None
    assert (got.q_a == qa).all() and (got.q_b == qb).all()
    assert cycles == 3 + 3 * 2


def test_the_comparison_names_a_table_that_differs():
    grid = parse_map(CORRIDOR)
    want = learn_double(grid, corridor_config())
    got = learn_double(grid, corridor_config())
    got.q_b = got.q_b.copy()
    got.q_b[2, 3] += 1
    assert first_learn_difference(got, want) == ("table q_b entry (state 2, action 3) differs: backend gave 1, "
                                                 "model gives 0")


def maps():
    """Small random maps (obstacles or walls) and a run on them."""
    return st.tuples(st.integers(1, 4), st.integers(2, 4), st.integers(0, 2 ** 16), st.booleans(), st.booleans(),
                     st.integers(1, 2 ** 32 - 1), st.integers(1, 12), st.sampled_from(["thesis", "warehouse"]),
                     st.sampled_from([8, 12, 16]))


@settings(max_examples=12, deadline=None)
@given(maps())
def test_random_maps_equal_the_model(case):
    rows, cols, map_seed, walls, slippery, seed, max_steps, rewards, q_bits = case
    grid = random_map(rows, cols, np.random.default_rng(map_seed), obstacle=Tile.W if walls else Tile.O)
    cfg = LearnConfig.make(6, max_steps, algo="double", slippery=slippery, seed=seed, rewards=rewards,
                           q_bits=q_bits, epsilon_decay=0.7, grid=grid)
    want = learn_double(grid, cfg)
    got, cycles = learn_double_amaranth(grid, cfg)
    assert first_learn_difference(got, want) is None
    assert (got.q_a == want.q_a).all() and (got.q_b == want.q_b).all() and got.policy == want.policy
    assert got.saturated == want.saturated
    # docs/spec.md 9.10: three cycles a step, plus the start cycle, INIT and the last record's cycle
    assert cycles == 3 * sum(r.steps for r in want.records) + 3


def test_saturation_is_flagged_and_equal():
    grid = parse_map("STTE")
    cfg = LearnConfig(algo="double", episodes=20, max_steps=8, q_bits=4, q_frac=0, r_step=3, r_obstacle=0,
                      r_goal=3, alpha_q=65535, gamma_q=65535, seed=9)   # returns of 3 a step: past the 4-bit 7
    want = learn_double(grid, cfg)
    assert want.saturated
    got, _ = learn_double_amaranth(grid, cfg)
    assert first_learn_difference(got, want) is None


def test_a_qtable_init_and_a_stalled_consumer():
    grid = parse_map("STOT\nTOTT\nTTTO\nOTTE")
    cfg = LearnConfig.make(8, 12, algo="double", slippery=True, rewards="warehouse", grid=grid, seed=3)
    init = (np.arange(64).reshape(16, 4) % 7 - 3) * 40
    want = learn_double(grid, cfg, q_init=init)
    got, cycles = learn_double_amaranth(grid, cfg, q_init=init, ready=lambda c: c % 3 == 0)
    assert first_learn_difference(got, want) is None
    assert cycles >= 3 * want.steps + 3


def test_icarus_equals_the_model(tmp_path):
    grid = parse_map("STWT\nTWTT\nTTOE")
    cfg = LearnConfig.make(15, 16, algo="double", slippery=True, rewards="warehouse", grid=grid, seed=5)
    want = learn_double(grid, cfg)
    got, cycles = learn_double_iverilog(grid, cfg, workdir=tmp_path)
    assert first_learn_difference(got, want) is None
    assert cycles == 3 * want.steps + 3


def test_verilator_equals_the_model(tmp_path):
    grid = parse_map("STOT\nTOTT\nTTTO\nOTTE")
    cfg = LearnConfig.make(15, 16, algo="double", slippery=True, rewards="warehouse", grid=grid, seed=6)
    want = learn_double(grid, cfg)
    got, cycles = learn_double_verilator(grid, cfg, workdir=tmp_path)
    assert first_learn_difference(got, want) is None
    assert cycles == 3 * want.steps + 3


def test_double_is_not_q_learning_on_a_stochastic_map():
    """A sanity check: the same run with --algo q learns another table (two tables, half the updates each)."""
    grid = parse_map("STOT\nTOTT\nTTTO\nOTTE")
    cfg = LearnConfig.make(200, 30, algo="double", slippery=True, rewards="warehouse", grid=grid)
    dq = learn_double(grid, cfg)
    q = learn(grid, LearnConfig(**{**cfg.as_dict(), "algo": "q"}))
    assert not np.array_equal(dq.q, q.q)
    assert not np.array_equal(dq.q_a, dq.q_b)
    assert (dq.q == (dq.q_a + dq.q_b) >> 1).all()


CLI = ["learn", "--map", "thesis4x4", "--episodes", "6", "--max-steps", "10", "--algo", "double", "--slippery"]


@pytest.mark.parametrize("backend", ["model", "amaranth"])
def test_cli_json(capsys, backend):
    assert main(CLI + ["--backend", backend, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    grid = load_map("thesis4x4")
    want = learn_double(grid, LearnConfig.make(6, 10, algo="double", slippery=True, grid=grid))
    assert out["q_a"] == want.q_a.tolist() and out["q_b"] == want.q_b.tolist() and out["q"] == want.q.tolist()
    assert out["policy"] == want.policy and out["saturated"] == want.saturated
    assert [Record.from_dict(r) for r in out["episodes"]] == want.records
    assert out["cycles"] == (None if backend == "model" else 3 * want.steps + 3)


@pytest.mark.parametrize("extra, named", [
    (["--agents", "8"], "--agents 8"), (["--backend", "amaranth", "--learner", "pipelined"], "--learner pipelined"),
    (["--backend", "gate"], "--backend gate"), (["--actions", "8"], "--actions"), (["--ties", "random"], "--ties"),
    (["--lag", "3"], "--lag"), (["--backend", "amaranth", "--starts", "random"], "--starts random"),
    (["--backend", "amaranth", "--ecc", "parity"], "--ecc parity"),
])
def test_refusals_exit_2_naming_the_option(capsys, extra, named):
    assert main(CLI + extra) == 2
    err = capsys.readouterr().err
    assert named in err and "Traceback" not in err
