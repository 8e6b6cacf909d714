"""VCDs read back (qaccel.pictures.vcd) against the simulation's own samples and a hand-written file, the
waveform renderer's data, and the learner's wall-bump waveform (qaccel.pictures.hazard) against the
fixed-point model (sw.learn)."""

import numpy as np
import pytest

from qaccel.flow.learn import learn_config
from qaccel.maps import load_map
from qaccel.memmap import MemMap
from qaccel.pack import pack
from qaccel.pictures.hazard import learner_pictures
from qaccel.pictures.vcd import read_vcd
from qaccel.pictures.waveform import Mark, Row, draw_waveform
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import simulate_amaranth
from sw.learn import learn

from conftest import random_q

HAND = """$timescale 1 fs $end
$scope module bench $end
$scope module top $end
$var wire 1 ! clk $end
$var wire 3 b! bus $end
$var wire 1 #! flag $end
$scope module sub $end
$var wire 1 0! clk $end
$upscope $end
$upscope $end
$upscope $end
$enddefinitions $end
#0
$dumpvars
0!
b0 b!
0#!
$end
#5
1!
b101 b!
#10
0!
1#!
#15
1!
bx1 b!
0#!
1#!
#20
0!
#25
1!
"""


def test_a_hand_written_vcd(tmp_path):
    """Identifier codes that begin with 'b', '#' or a digit; x bits read 0; the last change of a time wins."""
    (tmp_path / "hand.vcd").write_text(HAND)
    w = read_vcd(tmp_path / "hand.vcd")
    assert w.find("clk") == "bench.top.clk" and w.find("sub.clk") == "bench.top.sub.clk"
    assert w.rising_edges("clk") == [5, 15, 25]
    assert w.cycles(["bus", "flag"]) == {"bus": [0, 5, 1], "flag": [0, 1, 1]}
    with pytest.raises(KeyError, match="not found"):
        w.find("nothing")


def test_the_vcd_agrees_with_the_simulation(tmp_path):
    """cycles (docs/spec.md section 8.2) is the first cycle with done = 1 in the VCD; the trace port's
    values in the VCD are the ones the testbench sampled."""
    grid = load_map("thesis4x4")
    q = random_q(grid, 4, 3)
    run = RunConfig.make(4, 20, epsilon=9000, seed=11, slippery=True)
    trace = []
    records, cycles = simulate_amaranth(pack(grid, q), grid.start, run, trace=trace, vcd=tmp_path / "r.vcd")
    got = read_vcd(tmp_path / "r.vcd").cycles(["start", "done", "trace__valid", "trace__a", "trace__b",
                                               "trace__action", "trace__chosen"])
    assert got["start"][0] == 1 and got["done"].index(1) == cycles == sum(r.steps for r in records) + 2
    steps = [k for k, v in enumerate(got["trace__valid"]) if v]
    assert steps == list(range(1, len(trace) + 1))
    assert [(got["trace__a"][k], got["trace__b"][k], got["trace__action"][k], got["trace__chosen"][k])
            for k in steps] == [(t.a, t.b, t.action, t.chosen) for t in trace]


def test_draw_waveform_returns_its_rows(tmp_path):
    rows = [Row("clk", [1, 1, 1], "clock"), Row("bit", [0, 1, None], "bit"), Row("bus", [3, 3, None])]
    w = draw_waveform(rows, 7, tmp_path / "w.png", "t", [Mark(8, "here")], note="n")
    assert (w.first, w.cycles, w.rows["bus"], w.marks) == (7, 3, [3, 3, None], [(8, "here")])
    assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="lengths"):
        draw_waveform([Row("a", [1]), Row("b", [1, 2])], 0, tmp_path / "x.png", "t")


def test_the_wall_bump_is_the_models_update_read_back_next_cycle(tmp_path):
    grid = load_map("thesis4x4")
    cfg = learn_config(grid, 3)
    q_init = np.random.default_rng(2).integers(-3000, 9000, size=(16, 4))
    h = learner_pictures(grid, cfg, q_init, tmp_path)
    assert h.equal_to_model and h.wave is not None
    assert (tmp_path / "learner.wave_bump.png").read_bytes()[:4] == b"\x89PNG" and (tmp_path / "learner.vcd").exists()
    steps = []
    learn(grid, cfg, q_init, trace=steps)
    # the step of the bump: steps are in cycles 1, 2, ... (no bubble before a terminal or limit step)
    i = next(k for k, s in enumerate(steps) if (s.episode, s.step) == (h.episode, h.step))
    before = (grid.start if i == 0 or steps[i - 1].episode != h.episode else (steps[i - 1].a, steps[i - 1].b))
    s = steps[i]
    assert (s.a, s.b) == tuple(before) == h.position                     # a bump: s' = s
    state = grid.state(*h.position)
    assert (state, h.entry, h.new) in s.updates and s.chosen == h.entry
    table = np.array(q_init)                                             # the entry before this step's update
    for st in steps[:i]:
        for (u_s, u_a, u_v) in st.updates:
            table[u_s, u_a] = u_v
    assert h.old == table[state, h.entry] != h.new
    assert steps[i + 1].chosen == h.next_chosen
    rows, k = h.wave.rows, h.cycle - h.wave.first
    names = ("L", "R", "U", "D")
    assert rows[f"row read: Q[s][{names[h.entry]}]"][k] == h.old and rows[f"row read: Q[s][{names[h.entry]}]"][k + 1] == h.new
    assert rows["now lane writes"][k] == (h.position, h.entry, h.new)
    assert rows["position (a, b)"][k] == rows["position (a, b)"][k + 1] == h.position
    assert MemMap(4, 4).address(*h.position) == state                      # 4x4: addresses are states
