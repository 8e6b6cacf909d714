"""What a memory code costs, in the tools' reports (docs/spec.md section 10.3): ``synth --ecc`` beside the
design without a code (flip-flops counted by hand), ``flow --sweep --ecc``, and ``flow --ecc`` end to end
(coded artefacts on every backend, the cost table, the fault campaign, the metrics). No tool is
skipped when missing (as in CI)."""

import json

import numpy as np
import pytest

from qaccel.flow import ecc as ecc_flow
from qaccel.cli import main
from qaccel.runs.faults import Campaign
from qaccel.report.flow import FlowReport


@pytest.mark.parametrize("ecc,env_bits,policy_bits", [("parity", 3, 18), ("secded", 6, 23)])
def test_synth_ecc_beside_no_code(tmp_path, capsys, ecc, env_bits, policy_bits):
    out = tmp_path / "s"
    assert main(["synth", "--map", "thesis4x4", "--actions", "8", "--ecc", ecc, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    rep = json.loads((out / "report.json").read_text())
    assert rep["ecc"] == ecc
    # Every stored bit is read by the decoder, so none is removed: 16 words of k + c bits each
    # (no code: the tile codes and the 3 action bits only, tests/flow/test_flow.py).
    assert rep["asic"]["blocks"]["env_sram"]["flip_flops"] == 16 * env_bits
    assert rep["asic"]["blocks"]["action_sram"]["flip_flops"] == 16 * policy_bits
    base, coded = rep["ecc_costs"]
    assert (base["mode"], coded["mode"]) == ("none", ecc)
    none = json.loads((out / "synth_ecc_none" / "synth.json").read_text())
    assert base["area_um2"] == none["asic"]["total_um2"] and coded["area_um2"] == rep["asic"]["total_um2"]
    assert none["asic"]["blocks"]["action_sram"]["flip_flops"] == 16 * 3
    assert coded["stored_bits"] == {"env": env_bits, "policy": policy_bits}
    assert coded["area_um2"] > base["area_um2"] and coded["flip_flops"] > base["flip_flops"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__ecc__mode"] == ("none", "parity", "secded").index(ecc)
    assert metrics[f"qaccel__ecc__{ecc}__instance__area"] == rep["asic"]["total_um2"]
    assert metrics["qaccel__ecc__none__fmax__mhz"] == none["timing"]["fmax_mhz"]
    md = (out / "report.md").read_text()
    assert "## Memory protection" in md and f"| {ecc} | env {env_bits}, policy {policy_bits} |" in md
    assert f"ecc {ecc}:" in text and "vs none" in text


def test_synth_learn_ecc(tmp_path):
    out = tmp_path / "l"
    assert main(["synth", "--learn", "--map", "thesis4x4", "--q-bits", "6", "--ecc", "parity", "-o", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["ecc"] == "parity" and [c["mode"] for c in rep["ecc_costs"]] == ["none", "parity"]
    # Q memory: 16 rows of 4 entries of W + 1 bits; env 16 x 3
    assert rep["asic"]["blocks"]["q_memory"]["flip_flops"] == 16 * 4 * 7
    assert rep["ecc_costs"][1]["stored_bits"] == {"env": 3, "q entry": 7, "policy": 9}
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__learn__ecc__parity__instance__area"] == rep["asic"]["total_um2"]


def test_sweep_with_a_code(tmp_path):
    from qaccel.flow.sweep import run_sweep
    text = run_sweep(tmp_path, configs=[(2, 2, 4)], fpga=(), ecc="secded")
    rows = {(r["arch"], r["agents"]): r for r in json.loads((tmp_path / "sweep.json").read_text())}
    assert rows["pipelined", 2]["ecc"] is None                   # the two-agent top has no code
    for (arch, agents), row in rows.items():
        if agents == 2:
            continue
        base, coded = row["ecc"]
        assert base["area_um2"] == row["area_um2"] and coded["mode"] == "secded"
        assert coded["area_um2"] > row["area_um2"] and coded["flip_flops"] > row["flip_flops"]
        name = "2x2_4" + ("" if arch == "thesis" else f"_{arch}")
        metrics = json.loads((tmp_path / name / "metrics.json").read_text())
        assert metrics["qaccel__ecc__secded__instance__area"] == coded["area_um2"]
        assert f"| 4 | 2x2 | 4 | {arch} |" in text
    assert "Memory protection: secded next to no code" in text
    assert "Memory protection" in (tmp_path / "sweep.md").read_text()


def test_flow_with_secded_end_to_end(tmp_path, capsys, monkeypatch, thesis_q):
    qf = tmp_path / "q.npy"
    np.save(qf, thesis_q)
    monkeypatch.setattr(ecc_flow, "FLOW_UPSETS", {1: 80, 2: 40})
    out = tmp_path / "f"
    # --start 0,1: not the thesis case (no 10,000-episode reproduction, no learning sections)
    assert main(["flow", "--qtable", str(qf), "--start", "0,1", "-o", str(out), "--fpga", "none",
                 "--episodes", "8", "--max-steps", "30", "--ecc", "secded"]) == 0
    summary = capsys.readouterr().out
    assert "backends model = amaranth = iverilog = gate: yes" in summary and "faults, ecc secded, 1-bit" in summary
    rep = json.loads((out / "report.json").read_text())
    assert rep["ecc"] == "secded" and rep["synthesis"]["ecc"] == "secded"
    assert [c["mode"] for c in rep["ecc_costs"]["costs"]] == ["none", "parity", "secded"]
    assert rep["ecc_costs"]["costs"][2]["area_um2"] == rep["synthesis"]["asic"]["total_um2"]
    assert all(r["equal_to_model"] for r in rep["architectures"]["pipelined"]["backends"].values())
    faults = {(c["ecc"], c["bits"]): c for c in rep["faults"]}
    assert set(faults) == {(m, b) for m in ("none", "parity", "secded") for b in (1, 2)}
    assert all(c["unexpected"] == 0 and c["injected"] == (80 if c["bits"] == 1 else 40) for c in faults.values())
    assert faults["secded", 1]["silent"] == faults["secded", 2]["silent"] == 0
    assert "ecc_corrected" in (out / "verilog" / "qaccel_top.v").read_text()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__faults__secded__1bit__silent__rate"] == 0
    assert metrics["qaccel__faults__none__1bit__silent__rate"] == faults["none", 1]["rates"]["silent"]
    assert metrics["qaccel__ecc__parity__instance__area"] == rep["ecc_costs"]["costs"][1]["area_um2"]
    md = (out / "report.md").read_text()
    assert "## Memory protection" in md and "## Fault injection" in md and "| secded | 1 | 80 |" in md


def test_an_unexpected_campaign_outcome_is_a_flow_difference():
    """The flow exits 1 (BackendMismatch) on any difference; a campaign's unexpected outcomes are one."""
    bad = Campaign(map="m", arch="thesis", ecc="secded", bits=1, backend="verilator", seed=1, runs=5,
                   unexpected=2, problems=["Upset(...): silent, the code allows ['corrected', 'masked']"])
    rep = FlowReport.__new__(FlowReport)
    rep.faults, rep.thesis, rep.learning, rep.dynamic = [bad], None, None, None
    rep.simulation = type("S", (), {"runs": lambda self: []})()
    rep.architectures = None
    [(where, what)] = rep.differences()
    assert where == "fault campaign, ecc secded, 1-bit upsets" and what.startswith("2 unexpected outcomes: Upset")
