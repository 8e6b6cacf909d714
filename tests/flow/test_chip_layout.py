"""``qaccel layout`` end to end on the smallest design (the thesis4x4 inference accelerator, about
40 s): the figures are checked against the tools' own outputs and against each other, and a
planted netlist defect shows that LVS catches it, a planted off-grid via open that magic and netgen
catch it and the repair mends it. No tool is skipped when missing (as in CI)."""

import json
import re
import shutil

import numpy as np
import pytest

from qaccel.cli import main
from qaccel.layout import lvs, magic
from qaccel.layout.viarepair import repair_offset_vias

TOP = "qaccel_top"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("layout44")
    assert main(["layout", "--map", "thesis4x4", "-o", str(out)]) == 0
    return out, json.loads((out / "report.json").read_text()), json.loads((out / "metrics.json").read_text())


def test_outputs_are_written(run):
    out, _, _ = run
    for f in ("report.md", "metrics.json", "layout.png", "report.json", f"qflow/layout/{TOP}.gds",
              f"qflow/layout/{TOP}.mag", f"{TOP}.spef"):
        assert (out / f).stat().st_size > 0, f
    assert (out / "layout.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "![routed layout](layout.png)" in (out / "report.md").read_text()


def test_drc_and_lvs_are_clean_as_the_tools_say(run):
    out, rep, m = run
    magic_total = int(re.search(r"QACCEL-DRC-TOTAL (\d+)", (out / "qflow/layout/magic.log").read_text()).group(1))
    assert m["magic__drc_error__count"] == rep["drc"]["errors"] == magic_total == 0
    netgen = (out / "lvs/netgen.log").read_text()
    assert "Circuits match uniquely" in netgen
    assert m["design__lvs_error__count"] == 0 and rep["lvs"]["layout_devices"] == rep["cells"]


def test_every_synthesised_cell_is_placed_once(run):
    out, rep, m = run
    synth_cells = len(re.findall(r"^\s+[A-Z][A-Z0-9]*\s+\S+\s*\(", (out / "synth/asic_flat.v").read_text(), re.M))
    gates = sum(1 for line in (out / f"{TOP}.blif").read_text().splitlines() if line.startswith(".gate "))
    routed = (out / f"qflow/layout/{TOP}.def").read_text()
    comps = re.findall(r"^- (\S+) (\S+) \+ PLACED", routed.split("COMPONENTS", 1)[1].split("END COMPONENTS")[0], re.M)
    placed = [n for n, macro in comps if macro != "FILL"]
    assert synth_cells == gates == len(placed) == len(set(placed)) == rep["cells"] == m["design__instance__count"]
    assert rep["fill_cells"] == len(comps) - len(placed)


def test_areas_wires_and_timing_are_consistent(run):
    _, rep, m = run
    assert m["design__die__area"] >= m["design__core__area"] > m["design__instance__area"] > 0
    assert m["design__instance__utilization"] == pytest.approx(m["design__instance__area"] / m["design__core__area"],
                                                               abs=1e-4)
    assert 0.6 <= m["design__instance__utilization"] <= 1.0
    assert m["route__wirelength"] > 0 and m["route__vias"] > 0
    assert sum(rep["wirelength_by_layer_um"].values()) == pytest.approx(m["route__wirelength"], rel=1e-3)
    assert sum(r["wire_um"] for r in rep["blocks"].values()) == pytest.approx(m["route__wirelength"], rel=1e-3)
    # wires only slow a design down; a little slack for the propagated clock's skew either way
    assert 0 < m["qaccel__route__fmax__mhz"] <= 1.02 * m["qaccel__fmax__mhz"]
    assert m["qaccel__route__parasitic_cap"] > 0


def test_power_comes_from_the_gate_run_of_this_netlist(run):
    out, rep, m = run
    g = rep["gate_run"]
    assert g["equal_to_model"] and m["qaccel__gate_run__equal_to_model"] == 1
    assert g["vcd_cycles"] == g["cycles"]  # the VCD window is the run's own cycles (the testbench's CYCLES)
    assert g["vcd"] == str(out / "gate" / "activity.vcd")
    p62, pfmax = rep["power"]
    for p in (p62, pfmax):
        assert p["internal_mw"] + p["switching_mw"] + p["leakage_mw"] == pytest.approx(p["total_mw"])
        assert p["sequential_mw"] + p["combinational_mw"] == pytest.approx(p["total_mw"])
        assert p["internal_mw"] > 0 and p["switching_mw"] > 0 and p["leakage_mw"] > 0
        assert 0 < p["clock_pins_mw"] < p["sequential_mw"]   # the flip-flops' floor, below what they draw
    k = pfmax["clock_mhz"] / p62["clock_mhz"]
    assert pfmax["switching_mw"] == pytest.approx(k * p62["switching_mw"])
    assert pfmax["leakage_mw"] == pytest.approx(p62["leakage_mw"])
    assert m["power__total"] == pytest.approx(p62["total_mw"]) and m["qaccel__power__clock__mhz"] == 62.5
    assert m["qaccel__power__clock_pins"] == pytest.approx(p62["clock_pins_mw"])
    assert pfmax["clock_pins_mw"] == pytest.approx(k * p62["clock_pins_mw"])
    # energy per step = power / (clock x steps per cycle)
    assert p62["energy_per_step_pj"] == pytest.approx(p62["total_mw"] * 1e-3 / (62.5e6 * g["steps"] / g["cycles"]) * 1e12)


def test_lvs_catches_a_netlist_edit(run, tmp_path):
    out, _, _ = run
    spc = (out / f"lvs/{TOP}.spc").read_text()
    line = next(ln for ln in spc.splitlines() if ln.startswith("XNAND2X1_1 "))
    pins = line.split()
    pins[2] = pins[3] if pins[2] != pins[3] else pins[4]  # the output wired to another net
    edited = tmp_path / "edited.spc"
    edited.write_text(spc.replace(line, " ".join(pins)))
    r = lvs.run_lvs(out / f"qflow/layout/{TOP}.spice", edited, TOP, tmp_path)
    assert r.errors > 0 and r.first
    shutil.copy(out / f"lvs/{TOP}.spc", tmp_path / "same.spc")
    assert lvs.run_lvs(out / f"qflow/layout/{TOP}.spice", tmp_path / "same.spc", TOP, tmp_path).errors == 0


_TAP = re.compile(r"(\+ ROUTED metal1 \( (\d+) (\d+) \) \( (\d+) \* \) M2_M1 \n\s*NEW metal2 \( (\d+) (\d+) \) "
                  r"\( \* (\d+) \))")


def test_a_planted_via_open_is_caught_and_repaired(run, tmp_path):
    """Move a straight metal1 tap and its via 0.55 um off the metal2 wire it feeds, as qrouter did
    in the learner's layout: magic finds DRC errors and netgen the open; the repaired layout is clean."""
    out, _, m = run
    routed = (out / "qflow" / "layout" / f"{TOP}.def").read_text()
    assert m["qaccel__route__via_repairs"] == 0 and not (out / f"qflow/layout/{TOP}_unrepaired.def").exists()
    # a tap whose via is at the metal2 wire's start, the wire going down: move the tap up 0.55 um
    for mt in _TAP.finditer(routed):
        x0, y0, xv, x2, y2, y3 = (int(mt.group(k)) for k in range(2, 8))
        if xv == x2 and y0 == y2 and y3 < y2 - 100:
            break
    else:
        pytest.fail("no straight metal1 tap into a metal2 wire going down in the routed DEF")
    planted = routed.replace(mt.group(1), mt.group(1).replace(f"( {x0} {y0} ) ( {xv} * )",
                                                               f"( {x0} {y0 + 55} ) ( {xv} * )"), 1)
    schematic = out / "lvs" / f"{TOP}.spc"
    results = {}
    for name, text in (("planted", planted), ("repaired", repair_offset_vias(planted)[0])):
        d = tmp_path / name
        d.mkdir()
        (d / f"{TOP}.def").write_text(text)
        drc, _ = magic.run_magic(d, TOP)
        results[name] = drc.errors, lvs.run_lvs(d / f"{TOP}.spice", schematic, TOP, d).errors
    # the learner's symptoms: magic's metal spacing and area errors, netgen's open; then both clean
    assert results["planted"][0] > 0 and results["planted"][1] > 0
    assert results["repaired"] == (0, 0)


@pytest.mark.parametrize("argv, words", [
    (["--map", "nosuchmap"], "nosuchmap"),
    (["--map", "thesis4x4", "--density", "2"], "--density"),
    (["--map", "thesis4x4", "--stage-timeout", "0"], "--stage-timeout 0"),
    (["--map", "thesis4x4", "--qtable", "BAD"], "BAD"),
    (["--map", "thesis4x4", "-o", "FILE/sub"], "-o"),
])
def test_bad_input_exits_2(tmp_path, capsys, argv, words):
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((3, 4)))
    afile = tmp_path / "afile"
    afile.write_text("x")
    argv = [a.replace("BAD", str(bad)).replace("FILE", str(afile)) for a in argv]
    assert main(["layout"] + argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and words.replace("BAD", str(bad)).replace("FILE", str(afile)) in err
