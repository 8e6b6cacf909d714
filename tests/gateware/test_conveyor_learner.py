"""The conveyor accelerator (gateware/learn/conveyor.py, docs/spec.md 13.7) against the model sw/conveyor.py:
hand cases worked out from the spec, random small configs, a stalling consumer; cycles against 13.7's formula."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.backends.amaranth.conveyor import learn_conveyor_amaranth
from qaccel.prng import xorshift32
from sw.conveyor import ConveyorConfig, draw_worker, learn_conveyor


def expected_cycles(cfg, records):
    """docs/spec.md 13.7, computed here from the PRNG: 3 + per episode (worker draws + 3 per move)."""
    x, total = cfg.seed, 3
    for rec in records:
        x, cell, draws = draw_worker(x, cfg)
        assert cell == rec.worker
        for _ in range(rec.moves):
            x = xorshift32(x)
        total += draws + 3 * rec.moves
    return total


def upd(alpha, rho, m=0, gamma=65535, q_old=0):
    """docs/spec.md 9.2's update, written out (no clamp needed for these small values)."""
    t = rho + ((gamma * m) >> 16)
    return q_old + ((alpha * (t - q_old)) >> 16)


def check_equal(cfg, ready=None):
    """Run ``cfg`` on both; assert records, tables, saturated, cycles agree; return (result, cycles)."""
    res, cycles = learn_conveyor_amaranth(cfg, ready=ready)
    ref = learn_conveyor(cfg)
    assert res.records == ref.records
    np.testing.assert_array_equal(res.q_arm, ref.q_arm)
    np.testing.assert_array_equal(res.q_part, ref.q_part)
    assert res.saturated == ref.saturated
    if ready is None:
        assert cycles == expected_cycles(cfg, ref.records)
    return res, cycles


def only(q, entries):
    """The table ``q`` holds exactly ``entries`` ({(state, action): value}) and zeros elsewhere."""
    want = np.zeros_like(q)
    for (s, c), v in entries.items():
        want[s, c] = v
    np.testing.assert_array_equal(q, want)


def test_catch_in_one_step():
    # 2x2, seed 18: the arm goes up from (1, 0) onto the part at (0, 0), whose up move is clipped
    cfg = ConveyorConfig.make(episodes=1, rows=2, cols=2, max_moves=5, seed=18)
    res, cycles = check_equal(cfg)
    (rec,) = res.records
    assert (rec.outcome, rec.moves, rec.worker) == ("caught", 1, (0, 1))
    assert (rec.arm_return, rec.part_return) == (12800, -5120)          # R_catch, R_caught at F = 8
    # Va = Vb = 1: arm state o(1, 0) = 2*3 + 1 = 7; part o(-1, 0)*9 + o(0, -1) = 1*9 + 3 = 12; m = 0
    only(res.q_arm, {(7, 2): upd(cfg.arm.alpha_q, 12800)})
    only(res.q_part, {(12, 2): upd(cfg.part.alpha_q, -5120)})


def test_reach_in_one_step():
    # seed 9: the arm's down move is clipped, the part goes right onto the worker at (0, 1)
    cfg = ConveyorConfig.make(episodes=1, rows=2, cols=2, max_moves=5, seed=9)
    res, _ = check_equal(cfg)
    (rec,) = res.records
    assert (rec.outcome, rec.moves, rec.worker, rec.arm_return, rec.part_return) == ("reached", 1, (0, 1), -256, 12800)
    only(res.q_arm, {(7, 3): upd(cfg.arm.alpha_q, -256)})
    only(res.q_part, {(12, 1): upd(cfg.part.alpha_q, 12800)})


def test_obstacle_reset():
    # 3x3, obstacle (1, 0), seed 8, one move: the arm goes up onto it and back to (2, 0), the part right
    cfg = ConveyorConfig.make(episodes=1, rows=3, cols=3, obstacles=((1, 0),), max_moves=1, seed=8)
    res, _ = check_equal(cfg)
    (rec,) = res.records
    assert (rec.outcome, rec.moves, rec.worker, rec.arm_return, rec.part_return) == (
        "out of moves", 1, (1, 1), -5120, -256)
    # Va = Vb = 2 (5 a row, N = 25): arm o(2, 0) = 22; part o(-2, 0)*25 + o(-1, -1) = 2*25 + 6 = 56
    only(res.q_arm, {(22, 2): upd(cfg.arm.alpha_q, -5120)})
    only(res.q_part, {(56, 1): upd(cfg.part.alpha_q, -256)})


def test_move_budget_and_bootstrap():
    # 4x4, two moves a episode, several episodes: the budget ends them, later updates bootstrap (m != 0)
    cfg = ConveyorConfig.make(episodes=6, rows=4, cols=4, max_moves=2, seed=1)
    res, _ = check_equal(cfg)
    assert res.records[0].outcome == "out of moves" and res.records[0].moves == 2
    assert all(r.moves <= 2 for r in res.records)


def test_stalling_consumer():
    cfg = ConveyorConfig.make(episodes=8, rows=3, cols=2, max_moves=4, seed=5)
    _, slow = check_equal(cfg, ready=[0, 0, 0, 1])
    _, fast = check_equal(cfg)
    assert slow >= fast


def test_saturation_reported():
    # W = 4 at F = 0, every reward +3, gamma 1: the values climb past +7 and clamp
    from sw.conveyor import ConveyorRewards
    cfg = ConveyorConfig.make(episodes=3, rows=3, cols=3, max_moves=20, q_bits=4, q_frac=0, alpha_arm=0.9,
                              alpha_part=0.9, rewards=ConveyorRewards(step=3, catch=3, caught=3, reach=3, obstacle=3),
                              seed=8)
    res, _ = check_equal(cfg)
    assert res.saturated and res.q_arm.max() == 7


@st.composite
def configs(draw):
    rows, cols = draw(st.integers(2, 5)), draw(st.integers(1, 5))
    cells = [(a, b) for a in range(rows) for b in range(cols) if (a, b) not in ((0, 0), (rows - 1, 0))]
    obstacles = draw(st.lists(st.sampled_from(cells), max_size=2, unique=True)) if cells else []
    free = [c for c in cells if c not in obstacles]
    boxes = [(r, c) for r in range(1, rows + 1) for c in range(1, cols + 1)
             if any(a < r and b < c for a, b in free)]
    if not boxes:
        obstacles, boxes = [], [(rows, cols)]
        if not cells:
            rows, boxes = 3, [(3, cols)]
    wr, wc = draw(st.sampled_from(boxes))
    return ConveyorConfig.make(
        episodes=draw(st.integers(1, 4)), rows=rows, cols=cols, obstacles=obstacles, worker_rows=wr, worker_cols=wc,
        view=draw(st.sampled_from([None, 1, 2])), max_moves=draw(st.integers(1, 12)),
        alpha_arm=draw(st.sampled_from([0.1, 0.5, 0.9])), alpha_part=draw(st.sampled_from([0.3, 0.9])),
        gamma_arm=draw(st.sampled_from([1.0, 0.9])), gamma_part=draw(st.sampled_from([1.0, 0.5])),
        epsilon_start=draw(st.sampled_from([0.99, 0.5, 0.0])), seed=draw(st.integers(1, 2 ** 32 - 1)))


@settings(max_examples=25)
@given(configs())
def test_random_configs_equal_the_model(cfg):
    check_equal(cfg)


def test_default_config_a_few_episodes():
    # the seed's 10 x 10 grid and numbers with its five obstacles, view 3 (49 and 2401 rows): 3 episodes
    from sw.conveyor import SEED_OBSTACLES
    cfg = ConveyorConfig.make(episodes=3, max_moves=30, obstacles=SEED_OBSTACLES, view=3, seed=11)
    check_equal(cfg)


@pytest.mark.parametrize("seed", [0x9E3779B9])
def test_part_seed_when_the_xor_is_zero(seed):
    # seed ^ 0x9E3779B9 = 0: the part's PRNG takes the constant itself (agent_seed)
    cfg = ConveyorConfig.make(episodes=2, rows=3, cols=3, max_moves=6, seed=seed)
    check_equal(cfg)


VERILOG_CFG = dict(episodes=6, rows=4, cols=3, obstacles=((1, 1), (2, 0)), worker_rows=3, view=2, max_moves=10,
                   alpha_arm=0.5, gamma_arm=0.9, epsilon_start=0.6, seed=0xDEADBEEF)


def test_iverilog_equals_the_model(tmp_path):
    from qaccel.backends.iverilog.conveyor import learn_conveyor_iverilog
    cfg = ConveyorConfig.make(**VERILOG_CFG)
    res, cycles = learn_conveyor_iverilog(cfg, workdir=tmp_path)
    ref = learn_conveyor(cfg)
    assert res.records == ref.records
    np.testing.assert_array_equal(res.q_arm, ref.q_arm)
    np.testing.assert_array_equal(res.q_part, ref.q_part)
    assert res.saturated == ref.saturated
    assert cycles == expected_cycles(cfg, ref.records)


def test_verilator_equals_the_model(tmp_path):
    from qaccel.backends.verilator.conveyor import learn_conveyor_verilator
    cfg = ConveyorConfig.make(**VERILOG_CFG)
    res, cycles = learn_conveyor_verilator(cfg, workdir=tmp_path)
    ref = learn_conveyor(cfg)
    assert res.records == ref.records
    np.testing.assert_array_equal(res.q_arm, ref.q_arm)
    np.testing.assert_array_equal(res.q_part, ref.q_part)
    assert cycles == expected_cycles(cfg, ref.records)


CLI = ["--episodes", "5", "--seeds", "2", "--rows", "3", "--cols", "3", "--max-moves", "12", "--obstacles", "none"]


def test_cli_backend_amaranth_json(tmp_path, capsys):
    import json

    from qaccel.cli import main
    assert main(["conveyor", "-o", str(tmp_path), "--backend", "amaranth", "--json"] + CLI) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["backend"] == "amaranth" and doc["model"] == "fixed" and doc["seeds"] == [1, 2]
    for run, seed, cycles in zip(doc["runs"], (1, 2), doc["cycles"]):
        cfg = ConveyorConfig.make(episodes=5, rows=3, cols=3, max_moves=12, seed=seed)
        ref = learn_conveyor(cfg)
        assert run["records"] == [{"episode": r.episode, "outcome": r.outcome, "moves": r.moves,
                                   "worker": list(r.worker), "arm_return": r.arm_return,
                                   "part_return": r.part_return} for r in ref.records]
        assert run["q_arm"] == ref.q_arm.tolist() and run["q_part"] == ref.q_part.tolist()
        assert cycles == expected_cycles(cfg, ref.records)
    assert (tmp_path / "curve.json").exists()


def test_cli_backend_differs_exits_1(tmp_path, capsys, monkeypatch):
    import qaccel.backends.amaranth.conveyor as amaranth_conveyor
    from qaccel.cli import main
    real = amaranth_conveyor.learn_conveyor_amaranth

    def broken(cfg):
        res, cycles = real(cfg)
        res.q_part[0, 1] += 1
        return res, cycles

    monkeypatch.setattr(amaranth_conveyor, "learn_conveyor_amaranth", broken)
    assert main(["conveyor", "-o", str(tmp_path), "--backend", "amaranth", "--quiet"] + CLI) == 1
    assert "q_part[0][1]" in capsys.readouterr().err


def test_cli_backend_with_float_model_exits_2(tmp_path, capsys):
    from qaccel.cli import main
    assert main(["conveyor", "-o", str(tmp_path), "--backend", "iverilog", "--model", "float"] + CLI) == 2
    assert "--model float" in capsys.readouterr().err


def test_cli_model_backend_is_the_fixed_model(tmp_path, capsys):
    import json

    from qaccel.cli import main
    assert main(["conveyor", "-o", str(tmp_path), "--backend", "model", "--json"] + CLI) == 0
    doc = json.loads(capsys.readouterr().out)
    ref = learn_conveyor(ConveyorConfig.make(episodes=5, rows=3, cols=3, max_moves=12, seed=2))
    assert doc["model"] == "fixed" and "cycles" not in doc
    assert doc["runs"][1]["q_part"] == ref.q_part.tolist()
