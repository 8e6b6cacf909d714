"""The on-chip learning sections of the flow and ``qaccel synth --learn``: every figure comes from the
hardware run it describes, a disagreeing learning backend is reported and makes the flow exit 1.

Small runs only: a 2x2 map and a W = 4 learner (seconds to synthesise) for the synthesis and the
gate-level check, a few hundred episodes elsewhere. The default flow (10,000 episodes, the W = 16
learner) is not a test."""

import json
from dataclasses import replace

import numpy as np
import pytest

from conftest import eight_schedule as schedule
from conftest import exact_success
from qaccel.flow import run as flow_module
from qaccel.flow import learn as learn_flow
from qaccel.backends.iverilog import learner as learn_verilog
from qaccel.background import Background
from qaccel.cli import main
from qaccel.errors import UserError
from qaccel.flow.run import run_flow
from qaccel.runs.inference import BackendMismatch
from qaccel.learnconfig import LearnConfig
from qaccel.backends.registry import BACKENDS
from qaccel.maps import load_map, reachable
from qaccel.record import Record
from qaccel.report.flow import summary
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tiles import Tile
from sw.learn import learn, learn_eight
from sw.model import run as model_run
from sw.plots import success_per_block

TINY = "SF\nHG\n"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 2x2 map, a learning run on it and its learner (W = 4, 11-bit episode and 4-bit step
    counters) synthesised (seconds, where the flow's W = 16 learner takes minutes)."""
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.txt").write_text(TINY)
    grid = load_map(str(d / "tiny.txt"))
    cfg = LearnConfig.make(1500, 12, q_bits=4, slippery=True, seed=3, episode_bits=11, step_bits=4)
    syn = learn_flow.synthesize_learner(grid, cfg, d / "synth_learn")
    return {"grid": grid, "map": d / "tiny.txt", "cfg": cfg, "synth": syn}


def test_synth_learn_writes_the_learner_report(tiny, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["synth", "--learn", "--learner", "classic", "--map", str(tiny["map"]), "--q-bits", "4",
                 "--episode-bits", "11", "--step-bits", "4", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "qlearner_top" in text and "q_memory" in text and "Fmax" in text
    rep = json.loads((out / "report.json").read_text())
    assert rep["design"]["name"] == "qlearner_top"
    blocks = rep["asic"]["blocks"]
    assert {"q_memory", "policy_sram", "late_update", "now_update", "row_argmax", "env_sram"} <= set(blocks)
    assert blocks["q_memory"]["flip_flops"] == 4 * 4 * 4  # 4 cells x 4 actions x W = 4
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__learn__fmax__mhz"] == rep["timing"]["fmax_mhz"] > 0
    assert metrics["design__instance__area"] == rep["asic"]["total_um2"]
    assert metrics["synth__flip_flop__count"] == rep["asic"]["total_flip_flops"]
    # the inference accelerator's one step per cycle does not describe the learner
    assert "qaccel__steps_per_cycle" not in metrics and "qaccel__steps_per_second" not in metrics
    assert set(metrics["units"]) == set(metrics) - {"units", "tools"}
    md = (out / "report.md").read_text()
    assert "qlearner_top" in md and "q_memory" in md and "Fmax" in md
    assert (out / "asic_flat.v").exists()


@pytest.mark.parametrize("argv, needle", [
    (["--learn", "--qtable", "q.npy"], "--qtable"),
    (["--learn", "--value-bits", "12"], "--value-bits"),
    (["--q-bits", "12"], "--q-bits"),
    (["--learn", "--q-bits", "40"], "--q-bits"),
    (["--learn", "--episode-bits", "0"], "--episode-bits"),
])
def test_synth_learn_bad_options_exit_2(argv, needle, capsys, tmp_path):
    assert main(["synth", "--map", "thesis4x4", "-o", str(tmp_path)] + argv) == 2
    assert needle in capsys.readouterr().err


def test_first_reach_uses_a_sliding_window():
    recs = [Record.of(i, Tile.E if w else Tile.O, 3) for i, w in enumerate([0, 0, 1, 1, 0, 1, 1, 1])]
    assert learn_flow.first_reach(recs, 0.75, window=4) == 6     # episodes 3..6: 1,1,0,1 -> 3 of 4
    assert learn_flow.first_reach(recs, 1.0, window=3) == 8
    assert learn_flow.first_reach(recs, 1.0, window=4) is None
    assert learn_flow.first_reach(recs[:2], 0.0, window=4) is None  # no full window
    n, rate = learn_flow.sliding(recs, 4)
    assert list(n) == [4, 5, 6, 7, 8] and list(rate) == [0.5, 0.5, 0.75, 0.75, 0.75]


def test_best_success_bounds_every_table():
    grid = load_map("thesis4x4")
    best = learn_flow.best_success(grid, 100)
    import gymnasium as gym
    P = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True).unwrapped.P
    fig39 = exact_success(P, np.argmax(FIG_3_9_GYM, axis=1), 0, 100)
    assert fig39 <= best < fig39 + 0.01  # the thesis's table is nearly the best there is
    assert learn_flow.best_success(grid, 1) == 0.0  # the goal is 6 moves away
    # deterministic moves: the goal is reached for sure in 6 steps, not in 5
    assert learn_flow.best_success(grid, 6, slippery=False) == 1.0
    assert learn_flow.best_success(grid, 5, slippery=False) == 0.0


def test_dynamic_map_is_the_thesis_map_changed_and_solvable():
    g1, g2 = load_map("thesis4x4"), learn_flow.dynamic_map()
    assert g2.tiles.shape == g1.tiles.shape and g2.start == g1.start
    assert g1.tiles[3, 3] == Tile.E and g2.tiles[3, 3] == Tile.O and g2.tiles[2, 2] == Tile.E
    assert any(g2.tiles[c] == Tile.E for c in reachable(g2.tiles, g2.start))
    assert learn_flow.best_success(g2, 100) > learn_flow.TARGET_SUCCESS



def test_an_unreachable_dynamic_goal_is_refused(monkeypatch):
    monkeypatch.setattr(learn_flow, "DYNAMIC_MAP", ("SH", "HG"))
    with pytest.raises(RuntimeError, match="not reachable"):
        learn_flow.dynamic_map()


def test_on_chip_learning_figures_come_from_the_hardware_run(tiny, tmp_path):
    grid, cfg, syn = tiny["grid"], tiny["cfg"], tiny["synth"]
    trainer_q = np.random.default_rng(0).normal(size=(grid.n_states, 4))
    ocl, hw, used = learn_flow.on_chip_learning(grid, tmp_path, trainer_q, syn, cfg=cfg, eval_episodes=300,
                                                gate_episodes=6, eval_seed=2022)
    assert used == cfg
    want = learn(grid, cfg)
    r = ocl.run
    assert r.equal_to_model and r.difference is None and r.backend == "verilator"
    assert hw.records == want.records and np.array_equal(hw.q, want.q)
    # the curve's points are success per 1,000 of the hardware's records
    assert ocl.success_per_1000 == [[n, m] for n, m in success_per_block(hw.records)] and len(ocl.success_per_1000) == 2
    assert (tmp_path / ocl.curve).stat().st_size > 1000
    # updates per cycle = steps / cycles of that run; cycles = steps + bubbles + depth + 1
    t = ocl.throughput
    assert r.steps == t.steps == sum(x.steps for x in hw.records) == want.steps
    assert t.updates_per_cycle == r.steps / r.cycles and t.cycles == r.cycles
    assert r.cycles == r.steps + r.bubbles + 4 + 1 and r.bubbles >= 0
    assert t.fmax_mhz == syn.timing.fmax_mhz and t.updates_per_second == pytest.approx(t.updates_per_cycle * t.fmax_mhz * 1e6)
    # the learned table, q / 2^F, saved and run on the inference hardware
    q_float = np.load(tmp_path / ocl.qtable)
    assert np.array_equal(q_float, hw.q / 2.0 ** cfg.q_frac)
    lp = ocl.learned_policy
    recs = model_run(grid, q_float, 300, cfg.max_steps, 0, 2022, True)
    assert lp.equal_to_model and lp.hardware == lp.model == sum(x.reward for x in recs) / 300
    assert lp.gymnasium is None  # Gymnasium's FrozenLake is the thesis map only
    assert ocl.trainer_policy.hardware == sum(
        x.reward for x in model_run(grid, trainer_q, 300, cfg.max_steps, 0, 2022, True)) / 300
    # the gate-level check ran the fixture's netlist
    assert ocl.gate.backend == "gate" and ocl.gate.episodes == 6 and ocl.gate.equal_to_model
    assert ocl.best_success == learn_flow.best_success(grid, cfg.max_steps)


def test_a_disagreeing_learner_is_recorded(tiny, tmp_path, monkeypatch):
    grid, cfg = tiny["grid"], replace(tiny["cfg"], episodes=40)
    real = learn_verilog.learn_iverilog

    def off_by_one(*args, **kwargs):
        result, cycles = real(*args, **kwargs)
        result.q = result.q.copy()
        result.q[0, 1] += 1
        return result, cycles

    monkeypatch.setattr(BACKENDS["iverilog"], "learn", off_by_one)
    _, run = learn_flow.compare_learning("iverilog", grid, cfg)
    assert run.equal_to_model is False
    assert run.difference == (f"Q-table entry (state 0, action 1) differs: backend gave "
                              f"{learn(grid, cfg).q[0, 1] + 1}, model gives {learn(grid, cfg).q[0, 1]}")


def test_dynamic_environment_on_hardware(tmp_path):
    g1 = load_map("thesis4x4")
    c1 = learn_flow.learn_config(g1, 300)
    first = learn(g1, c1)
    dyn = learn_flow.dynamic_environment(first.q, c1, tmp_path, episodes=1100, window=200)
    g2 = learn_flow.dynamic_map()
    c2 = learn_flow.learn_config(g2, 1100, episode_bits=11)
    cont, zero = learn(g2, c2, q_init=first.q), learn(g2, c2)
    assert dyn.continued.equal_to_model and dyn.scratch.equal_to_model
    assert dyn.continued.start_table != "zero" and dyn.scratch.start_table == "zero"
    assert dyn.target == learn_flow.TARGET_SUCCESS < dyn.best_success
    assert dyn.continued_episodes == learn_flow.first_reach(cont.records, dyn.target, 200)
    assert dyn.scratch_episodes == learn_flow.first_reach(zero.records, dyn.target, 200)
    assert dyn.continued_per_1000 == [[n, m] for n, m in success_per_block(cont.records)]
    assert dyn.continued.success == sum(r.reward for r in cont.records) / 1100
    assert (tmp_path / dyn.curve).stat().st_size > 1000


def test_flow_learning_sections_and_a_disagreeing_learner(tiny, tmp_path, capsys, monkeypatch):
    """The thesis case with small learning runs: the sections are in report.json, report.md and
    metrics.json; a learning backend that disagrees gives equal_to_model false and exit 1 after
    they are written. The learner's synthesis is the fixture's (the W = 16 one takes minutes)."""
    syn = tiny["synth"]

    class Done:
        def __init__(self, *args, **kwargs):
            pass

        def result(self):
            return syn

        def cancel(self):
            pass

    monkeypatch.setattr(flow_module, "Background", Done)     # the syntheses, not the model's runs
    real = BACKENDS["verilator"].learn
    calls = []

    def second_run_off(*args, **kwargs):  # the dynamic environment's first run gives one record wrong
        result, cycles = real(*args, **kwargs)
        calls.append(1)
        if len(calls) == 2:
            result.records = result.records[:1] + [replace(result.records[1], steps=result.records[1].steps + 1)] \
                + result.records[2:]
        return result, cycles

    monkeypatch.setattr(BACKENDS["verilator"], "learn", second_run_off)
    out = tmp_path / "f"
    with pytest.raises(BackendMismatch, match="dynamic environment") as info:
        run_flow(flow_module.FlowConfig(outdir=out, fpga=(), train_episodes=300, sim_episodes=6, max_steps=30,
                                        learn_episodes=1200, dynamic_episodes=1000, gate_learn_episodes=0,
                                        learn_eval_episodes=500, learn_runs=11))
    assert info.value.exit_status == 1 and "record 1 differs" in str(info.value)
    rep = json.loads((out / "report.json").read_text())
    lr, dyn = rep["learning"], rep["dynamic"]
    assert lr["run"]["equal_to_model"] is True and lr["run"]["episodes"] == 1200
    assert dyn["continued"]["equal_to_model"] is False and dyn["continued"]["difference"].startswith("record 1")
    assert dyn["scratch"]["equal_to_model"] is True
    assert lr["throughput"]["updates_per_cycle"] == lr["run"]["steps"] / lr["run"]["cycles"]
    assert lr["learned_policy"]["episodes"] == 500 and lr["learned_policy"]["gymnasium"] is not None
    assert lr["gate"] is None
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__learn__equal_to_model"] == 0 and metrics["qaccel__backends__equal_to_model"] == 0
    assert metrics["qaccel__learn__updates_per_cycle"] == lr["throughput"]["updates_per_cycle"]
    assert metrics["qaccel__learn__fmax__mhz"] == syn.timing.fmax_mhz
    assert metrics["qaccel__learn__policy_success"] == lr["learned_policy"]["hardware"]
    assert metrics["qaccel__dynamic__scratch__episodes"] == dyn["scratch_episodes"]
    md = (out / "report.md").read_text()
    assert "## On-chip learning" in md and "## Dynamic environment" in md and "learn.curve.png" in md
    assert "QTAccel" in md and "Spanò" in md and "FAQ" in md and "learning on from the first table" in md
    assert (out / "learn.curve.png").exists() and (out / "dynamic.curve.png").exists()
    assert "| NO |" in md and "record 1 differs" in md
    e = lr["eight"]                                      # docs/spec.md 9.7, on Verilator against 11 model runs
    cfg = learn_flow.learn_config(load_map("thesis4x4"), 1200)
    want = learn_eight(load_map("thesis4x4"), cfg, 8, runs=11)
    assert e["equal_to_model"] is True and e["steps"] == [w.steps for w in want] and e["runs"] == 11
    assert e["updates_per_cycle"] == sum(e["steps"]) / e["cycles"] and e["idle_cycles"] == e["cycles"] - sum(e["steps"])
    assert e["cycles"] == schedule([w.steps for w in want], 16)[0]        # docs/spec.md 9.7 timing
    assert e["best"] == int(np.argmax(e["greedy_success"])) and e["best_policy"]["equal_to_model"] is True
    assert metrics["qaccel__eight__updates_per_cycle"] == e["updates_per_cycle"]
    assert metrics["qaccel__eight__policy_success"] == e["best_policy"]["hardware"]
    assert "### Eight learners on one pipelined datapath" in md
    assert np.load(out / "eight.npy").shape == (11, 16, 4) and metrics["qaccel__eight__runs"] == 11
    text = summary(info.value.report, out)
    assert "on-chip learning, 1200 slippery episodes on verilator: = model" in text
    assert "eight learners, 11 runs of 1200 slippery episodes on verilator: = model" in text
    assert "dynamic environment thesis4x4-moved-goal" in text and "(NOT = model)" in text


def test_background_returns_the_result_or_raises_the_error(tmp_path):
    grid = load_map("thesis4x4")
    assert Background(learn_flow.best_success, grid, 100).result() == learn_flow.best_success(grid, 100)
    job = Background(learn_flow.synthesize_learner, grid, learn_flow.learn_config(grid, 10),
                                tmp_path / "s", liberty=str(tmp_path / "none.lib"))
    with pytest.raises(UserError, match="none.lib"):
        job.result()


def test_learn_command_takes_the_learners_netlist(tiny, capsys, tmp_path):
    netlist = str(tiny["synth"].netlist)
    base = ["learn", "--map", str(tiny["map"]), "--episodes", "5", "--max-steps", "12", "--q-bits", "4",
            "--episode-bits", "11", "--step-bits", "4", "--slippery", "--seed", "3", "--learner", "classic"]
    assert main(base + ["--backend", "gate", "--netlist", netlist, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["backend"] == "gate" and len(out["episodes"]) == 5 and out["cycles"] > 0
    assert main(base + ["--backend", "iverilog", "--netlist", netlist]) == 2
    assert "only with --backend gate" in capsys.readouterr().err
    assert main(base + ["--backend", "gate", "--netlist", str(tmp_path / "none.v")]) == 2
    assert "no such file" in capsys.readouterr().err
    wider = [x if x != "11" else "12" for x in base]  # an episode counter the netlist was not built for
    assert main(wider + ["--backend", "gate", "--netlist", netlist]) == 2
    assert "episodes is 11 bits" in capsys.readouterr().err
