"""The sweep's plots (qaccel.pictures.sweep_plots) on hand-made sweep rows: every point drawn is a row's
figure, the learner's and the FPGA's where the rows have them, and the thesis's and published points
are marked. The end-to-end case (a real tiny sweep) is tests/flow/test_flow.py's sweep test."""

import json

import pytest

from qaccel import thesis
from qaccel.pictures.sweep_plots import sweep_figure
from qaccel.sweep import SweepFpga, SweepLearner, SweepRow


def row(states, actions, area_mm2, fmax, fpga=None, learner=None):
    side = int(states ** 0.5)
    return SweepRow(rows=side, cols=side, states=states, actions=actions, area_um2=area_mm2 * 1e6, area_mm2=area_mm2,
                    cells=1, flip_flops=1, transistors=1, fmax_mhz=fmax, steps_per_second=None if fmax is None else fmax * 1e6,
                    critical_path="x", verilog_equals_model=True, difference=None, fpga=fpga, learner=learner)


def learner(kind, area_um2, fmax, model_um2=2e5):
    return SweepLearner(q_memory=kind, q_memory_bits=1, area_um2=area_um2, cells=1, flip_flops=1, fmax_mhz=fmax,
                        critical_path="x", q_memory_um2=model_um2, q_memory_model_um2=model_um2, seconds=1)


def test_every_point_is_a_rows_figure(tmp_path):
    rows = [row(16, 4, 0.05, 200.0, SweepFpga("ecp5-25k", 225, 100, 108.0), learner("flip-flops", 6e5, 54.0)),
            row(64, 4, 0.10, 170.0, SweepFpga("ecp5-25k", 244, 120, 75.0), learner("macro", 9e5, 50.0)),
            row(16, 8, 0.06, 195.0, SweepFpga("ecp5-25k", 236, 110, 100.0)),
            row(64, 8, 0.11, None, SweepFpga("ecp5-25k", 268, 130, None))]       # an unconstrained Fmax: no point
    drawn = sweep_figure(rows, tmp_path / "s.png")
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    s = drawn.series
    assert s["area"]["inference, 4 actions"] == [[16, 0.05], [64, 0.10]]
    assert s["area"]["inference, 8 actions"] == [[16, 0.06], [64, 0.11]]
    assert s["fmax"]["inference ASIC, 8 actions"] == [[16, 195.0]]
    assert s["fmax"]["inference ecp5-25k, 4 actions"] == [[16, 108.0], [64, 75.0]]
    assert s["luts"]["inference, 8 actions"] == [[16, 236], [64, 268]]
    assert s["rate"]["inference, 4 actions (steps/s)"] == [[16, 200e6], [64, 170e6]]
    # with its Q memory: in the cells (flip-flops), or the macro's model beside them
    assert s["area"]["learner, 4 actions (with Q memory)"] == [[16, 0.6], [64, pytest.approx(0.9 + 0.2)]]
    assert s["rate"]["learner, 4 actions (updates/s)"] == [[16, 54e6], [64, 50e6]]
    assert "learner, 8 actions (with Q memory)" not in s["area"]
    assert ("thesis chip with pads (25 mm²)", 16, thesis.CHIP_AREA_MM2) in drawn.anchors["area"]
    assert (f"thesis clock ({thesis.CLOCK_MHZ:g} MHz)", 16, thesis.CLOCK_MHZ) in drawn.anchors["fmax"]
    faq = [a for a in drawn.anchors["fmax"] if a[0].startswith("FAQ")]
    assert faq == [(faq[0][0], (16, 64), (211.0, 300.0))]          # its 16..262,144 states, cut to the sweep's
    assert {a[1] for a in drawn.anchors["rate"]} == {8, 256, None}   # Spanò's two points, QTAccel's line


def test_rows_as_sweep_json_dicts_and_no_fpga(tmp_path):
    from dataclasses import asdict
    rows = json.loads(json.dumps([asdict(row(4, 4, 0.02, 250.0)), asdict(row(9, 8, 0.03, 240.0))]))
    drawn = sweep_figure(rows, tmp_path / "s.png")
    assert "luts" not in drawn.series and drawn.series["fmax"]["inference ASIC, 4 actions"] == [[4, 250.0]]
    assert drawn.series["area"]["inference, 8 actions"] == [[9, pytest.approx(0.03)]]
