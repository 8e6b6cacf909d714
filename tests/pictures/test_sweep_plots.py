"""The sweep's plots (qaccel.pictures.sweep_plots) on hand-made sweep rows: every point drawn is a row's
figure -- both tops, every FPGA device, the learner where the rows have one -- and the thesis's and the
published points are marked. The end-to-end cases (real tiny sweeps) are in tests/flow/test_flow.py."""

import json
from dataclasses import asdict

import pytest

from qaccel import thesis
from qaccel.pictures.sweep_plots import sweep_figure
from qaccel.flow.sweep import SweepFpga, SweepLearner, SweepRow


def row(states, actions, area_mm2, fmax, devices=(), learner=None, arch="thesis", agents=1):
    side = int(states ** 0.5)
    return SweepRow(rows=side, cols=side, states=states, actions=actions, area_um2=area_mm2 * 1e6,
                    area_mm2=area_mm2, cells=1, flip_flops=1, transistors=1, fmax_mhz=fmax,
                    steps_per_second=None if fmax is None else fmax * 1e6, critical_path="x",
                    verilog_equals_model=True, difference=None, fpga=devices[0] if devices else None,
                    learner=learner, arch=arch, devices=list(devices), agents=agents)


def learner(kind, area_um2, fmax, model_um2=2e5):
    return SweepLearner(q_memory=kind, q_memory_bits=1, area_um2=area_um2, cells=1, flip_flops=1, fmax_mhz=fmax,
                        critical_path="x", q_memory_um2=model_um2, q_memory_model_um2=model_um2, seconds=1)


def ice(luts, fmax, fits=True):
    return SweepFpga("ice40-up5k", luts, 10, fmax, fits=fits)


def ecp(luts, fmax, brams=0):
    return SweepFpga("ecp5-25k", luts, 10, fmax, brams=brams)


def test_every_point_is_a_rows_figure(tmp_path):
    rows = [row(16, 4, 0.05, 200.0, [ice(280, 21.0), ecp(225, 108.0)], learner("flip-flops", 6e5, 54.0)),
            row(64, 4, 0.10, 170.0, [ice(5400, None, fits=False), ecp(244, 75.0)], learner("macro", 9e5, 50.0)),
            row(16, 8, 0.06, 195.0, [ice(300, 20.0), ecp(236, 100.0)]),
            row(64, 8, 0.11, None, [ice(400, 18.0), ecp(268, None)]),        # no constrained path: no Fmax point
            row(16, 4, 0.04, 230.0, [ice(200, 70.0), ecp(190, 150.0, brams=2)], arch="pipelined"),
            row(16, 4, 0.07, 260.0, [ice(260, 67.0)], arch="pipelined", agents=2)]
    drawn = sweep_figure(rows, tmp_path / "s.png")
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    s = drawn.series
    assert s["area"]["thesis top, 4 actions"] == [[16, 0.05], [64, 0.10]]
    assert s["area"]["thesis top, 8 actions"] == [[16, 0.06], [64, 0.11]]
    assert s["area"]["pipelined top, 4 actions"] == [[16, 0.04]]
    assert s["fmax"]["pipelined x2 top, 4 actions"] == [[16, 260.0]]            # two agents: a top of its own
    assert s["fpga_fmax"]["ice40-up5k, pipelined x2 top, 4 actions"] == [[16, 67.0]]
    assert s["fmax"]["thesis top, 8 actions"] == [[16, 195.0]]
    assert s["fpga_fmax"]["ecp5-25k, thesis top, 4 actions"] == [[16, 108.0], [64, 75.0]]
    assert s["fpga_fmax"]["ice40-up5k, thesis top, 4 actions"] == [[16, 21.0]]          # 64 states: no fit
    assert s["fpga_fmax"]["ecp5-25k, pipelined top, 4 actions"] == [[16, 150.0]]
    assert s["luts"]["ice40-up5k, thesis top, 4 actions"] == [[16, 280], [64, 5400]]
    assert drawn.hollow["luts"] == {"ice40-up5k, thesis top, 4 actions": [64]}        # drawn hollow
    assert s["rate"]["thesis top, 4 actions (steps/s)"] == [[16, 200e6], [64, 170e6]]
    assert s["rate"]["ecp5-25k, pipelined top, 4 actions (steps/s)"] == [[16, 150e6]]
    # the learner with its Q memory: in the cells (flip-flops), or the macro's model beside them
    assert s["area"]["learner, 4 actions (with Q memory)"] == [[16, 0.6], [64, pytest.approx(0.9 + 0.2)]]
    assert drawn.hollow["area"] == {"learner, 4 actions (with Q memory)": [64]}
    assert s["rate"]["learner, 4 actions (updates/s)"] == [[16, 54e6], [64, 50e6]]
    assert "learner, 8 actions (with Q memory)" not in s["area"]
    assert ("thesis chip with pads (25 mm²)", 16, thesis.CHIP_AREA_MM2) in drawn.anchors["area"]
    assert (f"thesis clock ({thesis.CLOCK_MHZ:g} MHz)", 16, thesis.CLOCK_MHZ) in drawn.anchors["fmax"]
    [faq] = drawn.anchors["fpga_fmax"]
    assert faq[1:] == ((16, 64), (211.0, 300.0))                   # its 16..262,144 states, cut to the sweep's
    assert {a[1] for a in drawn.anchors["rate"]} == {8, 256, None}   # Spanò's two points, QTAccel's line


def test_rows_as_sweep_json_dicts_and_no_fpga(tmp_path):
    rows = json.loads(json.dumps([asdict(row(4, 4, 0.02, 250.0)), asdict(row(9, 8, 0.03, 240.0))]))
    drawn = sweep_figure(rows, tmp_path / "s.png")
    assert "luts" not in drawn.series and drawn.series["fmax"]["thesis top, 4 actions"] == [[4, 250.0]]
    assert drawn.series["area"]["thesis top, 8 actions"] == [[9, pytest.approx(0.03)]]
    assert "fpga_fmax" not in drawn.anchors        # FAQ starts at 16 states, where this sweep ends: no band
