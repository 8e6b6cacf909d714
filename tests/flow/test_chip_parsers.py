"""The readers of the layout tools' outputs (qaccel/layout/), on small excerpts of real files:
a routed DEF of qrouter, qrouter's RC file, magic's DRC listing, netgen's comp.json, an Icarus
VCD, OpenSTA's per-instance power lines. Every expected number is worked out by hand here."""

import json

import pytest

from qaccel.errors import UserError
from qaccel.layout import block_table, core_box
from qaccel.layout.deffile import parse_def
from qaccel.layout.lvs import count_lvs
from qaccel.layout.magic import parse_drc
from qaccel.layout.netlist import FANOUT_BLOCK, cell_block, netlist_lines
from qaccel.layout.pins import PIN_LENGTH_UM, lengthen_pins
from qaccel.layout.power import figures, gate_pins, parse_power_lines, weigh
from qaccel.layout.spef import parse_rc_line, spef_text
from qaccel.layout.vcd import activity
from qaccel.synth import TOP_BLOCK

# A routed DEF as place2def.tcl + qrouter write it (cut to two cells, two pins, one net).
DEF = """VERSION 5.6 ;
DIVIDERCHAR "/" ;
BUSBITCHARS "<>" ;
DESIGN qaccel_top ;
UNITS DISTANCE MICRONS 100 ;

DIEAREA ( -320 -300 ) ( 28640 20300 ) ;

COMPONENTS 3 ;
- NAND2X1_2 NAND2X1 + PLACED ( 10920 50 ) S ;
- DFFPOSX1_165 DFFPOSX1 + PLACED ( 0 1050 ) FN ;
- FILL_0_0_0 FILL + PLACED ( 2400 50 ) N ;
END COMPONENTS

PINS 2 ;
- vdd + NET vdd
  + LAYER metal6 ( -80 -40 ) ( 80 40 )
  + PLACED ( 3920 -260 ) N ;
- max_steps[0] + NET max_steps[0]
  + LAYER metal2 ( -15 -15 ) ( 15 15 )
  + PLACED ( 25440 -200 ) N ;
END PINS

NETS 1 ;
- results__valid
  ( PIN results__valid )
  ( DFFPOSX1_165 Q )
  ( NAND2X1_2 A )
+ ROUTED metal1 ( 14000 1200 ) M2_M1
  NEW metal2 ( 14000 1200 ) ( * 1300 ) M3_M2
  NEW metal3 ( 14000 1300 ) ( 12560 * ) M3_M2
  NEW metal1 ( 12560 1400 ) ( * 1300 ) ( 12480 * ) ;
END NETS

SPECIALNETS 1 ;
- vdd
+ FIXED metal1 40 ( 3920 50 ) ( * * ) viagen21_post
  NEW metal6 160 ( 3920 -300 ) ( * 20300 ) ;
END SPECIALNETS

END DESIGN
"""


def test_def_reader_areas_wires_and_power():
    d = parse_def(DEF)
    assert d.design == "qaccel_top" and d.units == 100
    assert d.die == (-3.2, -3.0, 286.4, 203.0)
    assert d.die_area_um2 == pytest.approx(289.6 * 206.0)
    assert [c.name for c in d.components] == ["NAND2X1_2", "DFFPOSX1_165", "FILL_0_0_0"]
    assert d.components[1].x == 0.0 and d.components[1].y == 10.5 and d.components[1].orient == "FN"
    # metal2: 1200 -> 1300 (1 um); metal3: 14000 -> 12560 (14.4 um); metal1: 1400 -> 1300 then 12560 -> 12480
    assert d.wirelength_um("metal2") == pytest.approx(1.0)
    assert d.wirelength_um("metal3") == pytest.approx(14.4)
    assert d.wirelength_um("metal1") == pytest.approx(1.0 + 0.8)
    assert d.wirelength_um() == pytest.approx(17.2)
    assert [v[1] for v in d.vias] == ["M2_M1", "M3_M2", "M3_M2"]
    assert len(d.power) == 1 and d.power[0].width == 1.6 and d.power[0].length == pytest.approx(206.0)
    pin = next(p for p in d.pins if p.name == "max_steps[0]")
    assert pin.rect == (254.25, -2.15, 254.55, -1.85)
    macros = {"NAND2X1": (2.4, 10.0), "DFFPOSX1": (9.6, 10.0), "FILL": (0.8, 10.0)}
    assert core_box(d.components, macros) == pytest.approx((0.0, 0.5, 111.6, 20.5))


def test_pins_grow_inward_from_their_edge_and_power_pins_stay():
    text, n = lengthen_pins(DEF)
    assert n == 1
    pin = next(p for p in parse_def(text).pins if p.name == "max_steps[0]")
    x1, y1, x2, y2 = pin.rect
    assert (x1, x2) == (254.25, 254.55)                       # width unchanged
    assert y1 == pytest.approx(-3.0) and y2 - y1 == pytest.approx(PIN_LENGTH_UM)  # from the bottom edge up
    assert next(p for p in parse_def(text).pins if p.name == "vdd").rect == (38.4, -3.0, 40.0, -2.2)


def test_block_of_a_flattened_yosys_cell():
    blocks = ["(top)", "coord_unit", "coord_unit.a_first", "prng"]
    assert cell_block("$flatten\\coord_unit.\\a_first.$abc$3489$blif$3489$21", blocks) == "coord_unit.a_first"
    assert cell_block("$flatten\\coord_unit.$abc$3489$blif$3489$2", blocks) == "coord_unit"
    assert cell_block("prng.next[1]_reg", blocks) == "prng"
    assert cell_block("epsilon$30[4]_reg", blocks) == TOP_BLOCK
    assert cell_block("fanout_buf_91_23", blocks) == FANOUT_BLOCK


def test_blif_names_instances_as_qflow_does_and_refuses_constants():
    module = {"ports": {"a": {"direction": "input", "bits": [2, 3]}, "y": {"direction": "output", "bits": [5]}},
              "cells": {"$abc$1": {"type": "NAND2X1", "connections": {"A": [2], "B": [3], "Y": [4]}},
                        "$scope": {"type": "$scopeinfo", "connections": {}},
                        "u.x_reg": {"type": "INVX1", "connections": {"A": [4], "Y": [5]}},
                        "$abc$2": {"type": "NAND2X1", "connections": {"A": [4], "B": [2], "Y": [6]}}}}
    lines, inst, nets = netlist_lines(module, "t", ["(top)", "u"])
    assert lines[1:4] == [".model t", ".inputs a[0] a[1]", ".outputs y"]
    assert lines[4:7] == [".gate NAND2X1 A=a[0] B=a[1] Y=n4", ".gate INVX1 A=n4 Y=y", ".gate NAND2X1 A=n4 B=a[0] Y=n6"]
    assert inst == {"NAND2X1_1": ("$abc$1", "NAND2X1", "(top)"), "INVX1_1": ("u.x_reg", "INVX1", "u"),
                    "NAND2X1_2": ("$abc$2", "NAND2X1", "(top)")}
    assert nets == 5
    module["cells"]["$abc$2"]["connections"]["B"] = ["1"]
    with pytest.raises(UserError, match="constant"):
        netlist_lines(module, "t", ["(top)"])


# A line of qrouter's RC file (net n1506 of the thesis4x4 layout).
RC = ("n1506 1 BUFX4_13/Y 8 ( 4.69333 0.00109392 ( 0.266667 6.57e-05 NOR2X1_16/B , ( 0.8 0.0001971 ( 2.4 "
      "0.0005289 ( 2.13333 0.0004632 ( 0.8 0.0001971 NOR2X1_110/B ) , ( 6.18667 0.00140568 ( 0.266667 6.57e-05 "
      "NOR2X1_6/B , ( 6.50667 0.00158436 NOR2X1_4/B ) ) ) ) , ( 4.26667 0.0010512 INVX1_77/A ) ) , ( 5.97333 "
      "0.00145296 ( 0.266667 6.57e-05 NOR2X1_8/B , ( 1.28 0.00027792 ( 0.426667 0.00010512 NOR2X1_10/B ) , "
      "( 1.92 0.00042936 NOR2X1_14/B ) ) ) ) ) ) ) ")


def test_rc_tree_and_its_spef():
    net = parse_rc_line(RC)
    assert (net.name, net.driver, net.receivers) == ("n1506", "BUFX4_13/Y", 8)
    pins = sorted(n.pin for n in net.nodes() if n.pin)
    assert pins == sorted(["NOR2X1_16/B", "NOR2X1_110/B", "NOR2X1_6/B", "NOR2X1_4/B", "INVX1_77/A", "NOR2X1_8/B",
                           "NOR2X1_10/B", "NOR2X1_14/B"])
    caps = [0.00109392, 6.57e-05, 0.0001971, 0.0005289, 0.0004632, 0.0001971, 0.00140568, 6.57e-05, 0.00158436,
            0.0010512, 0.00145296, 6.57e-05, 0.00027792, 0.00010512, 0.00042936]
    assert net.cap_pf == pytest.approx(sum(caps))
    assert len(net.nodes()) == len(caps)
    text = spef_text([net], "qaccel_top", ["clk"], ["done"])
    assert f"*D_NET n1506 {sum(caps):.6g}" in text
    assert "*I BUFX4_13:Y O" in text and "*I NOR2X1_4:B I" in text
    body = text.split("*CAP", 1)[1].split("*RES", 1)
    spef_caps = [float(line.split()[-1]) for line in body[0].strip().splitlines()]
    assert sum(spef_caps) == pytest.approx(sum(caps))          # half of each section at each end
    res = [line.split() for line in body[1].split("*END")[0].strip().splitlines()]
    assert len(res) == len(caps) and res[0][1:] == ["BUFX4_13:Y", "n1506:1", "4.69333"]


def test_drc_listing():
    out = ("Loading ...\nQACCEL-DRC Metal2 area < 20 (Mosis #+++) | 9 | 30 2028 34 2032\n"
           "QACCEL-DRC Metal3 area < 20 (Mosis #+++) | 5 | -26 288 -22 292\nQACCEL-DRC-TOTAL 14\n")
    r = parse_drc(out)
    assert r.errors == 14 and [v.count for v in r.violations] == [9, 5]
    assert r.violations[0].first_box_um == (3.0, 202.8, 3.4, 203.2)
    assert r.first.startswith("Metal2 area < 20")
    assert parse_drc("QACCEL-DRC-TOTAL 0\n").first is None
    with pytest.raises(UserError):
        parse_drc("magic crashed\n")


def test_lvs_counting_as_qflow_count_lvs():
    clean = [{"name": ["qaccel_top"], "devices": [[["NAND2X1", 209], ["DFFPOSX1", 176]]], "nets": [1526],
              "badnets": [], "badelements": [], "pins": [["clk", "rst"], ["clk", "rst"]]}]
    r = count_lvs(clean, "Result: Circuits match uniquely.")
    assert r.errors == 0 and r.first is None and r.layout_devices == r.schematic_devices == 385
    bad = [{"name": ["qaccel_top", "qaccel_top"], "devices": [[["NAND2X1", 209]], [["NAND2X1", 208], ["INVX1", 1]]],
            "nets": [1526, 1527], "badnets": [[["n1", "n2"]]], "badelements": [], "pins": [["clk"], ["clk"]]}]
    r = count_lvs(bad)
    # NAND2X1 differs by 1, INVX1 by 1, nets by 1, one unmatched net
    assert (r.device_count_difference, r.net_count_difference, r.unmatched_nets, r.errors) == (2, 1, 1, 4)
    assert r.first == "INVX1: 0 in the layout, 1 in the netlist"


VCD = """$timescale 1ps $end
$scope module tb $end
$scope module dut $end
$var wire 1 ! clk $end
$var wire 1 " done $end
$var wire 1 # n5 $end
$var wire 3 $ bus [2:0] $end
$upscope $end
$upscope $end
$enddefinitions $end
#100
$dumpvars
0!
0"
1#
b0 $
$end
#150
1!
b101 $
#200
0!
0#
#250
1!
b100 $
#300
0!
1#
#350
1!
1"
#400
0!
b0 $
"""


def test_vcd_activity_in_the_run_window(tmp_path):
    p = tmp_path / "a.vcd"
    p.write_text(VCD)
    a = activity(p)
    assert (a.start, a.end, a.cycles) == (100, 350, 3)      # done rises at 350; changes after it are not counted
    assert a.toggles["n5"] == 2 and a.duty["n5"] == pytest.approx((100 + 50) / 250)
    assert (a.toggles["bus[0]"], a.toggles["bus[1]"], a.toggles["bus[2]"]) == (2, 0, 1)
    assert a.duty["bus[2]"] == pytest.approx(200 / 250) and a.duty["bus[0]"] == pytest.approx(100 / 250)
    assert a.per_cycle("n5") == pytest.approx(2 / 3)


def test_power_weighing_by_the_vcd(tmp_path):
    blif = tmp_path / "t.blif"
    blif.write_text(".model t\n.inputs a clk\n.outputs q\n.gate INVX1 A=a Y=n1\n.gate DFFPOSX1 D=n1 CLK=clk Q=q\n.end\n")
    pins = gate_pins(blif, {"INVX1": {"A": "input", "Y": "output"},
                            "DFFPOSX1": {"D": "input", "CLK": "input", "Q": "output"}})
    assert pins[0] == ("INVX1_1", "A", "a", "input") and pins[3] == ("DFFPOSX1_1", "CLK", "clk", "input")
    text = ("QP 0.0 INVX1_1 0.0 0.0 1e-11\nQP 1.0 INVX1_1 2e-6 4e-6 1e-11\n"
            "QP 0.0 DFFPOSX1_1 3e-5 0.0 2e-10\nQP 1.0 DFFPOSX1_1 5e-5 6e-6 2e-10\nQC a 1e-14\n")
    inst, caps = parse_power_lines(text)
    assert inst["DFFPOSX1_1"][1.0] == (5e-5, 6e-6, 2e-10) and caps == {"a": 1e-14}

    class Act:
        toggles = {"a": 10, "n1": 10, "q": 4, "clk": 200}

        def per_cycle(self, net):
            return self.toggles[net] / 100

    w = weigh(inst, pins, Act())
    # INVX1: pins a, n1 toggle 0.1 per cycle -> internal 0.1 x 2e-6; switching 0.1 x 4e-6
    assert w["INVX1_1"] == pytest.approx((0.1 * 2e-6, 0.1 * 4e-6, 1e-11, 0.0))
    # DFF: clock part 3e-5 kept, data pins D (0.1) and Q (0.04) -> mean 0.07 of the 2e-5 rest; switching 0.04 x 6e-6
    assert w["DFFPOSX1_1"] == pytest.approx((3e-5 + 0.07 * 2e-5, 0.04 * 6e-6, 2e-10, 3e-5))
    # at twice the analysis clock: the flip-flop's clock-pin floor is its activity-0 internal power, doubled
    f = figures(w, 0.0, 62.5, 125.0, 1.0, {"DFFPOSX1_1"})
    assert f.clock_pins_mw == pytest.approx(2 * 3e-5 * 1e3)
    assert f.sequential_mw == pytest.approx(2 * (3e-5 + 0.07 * 2e-5 + 0.04 * 6e-6) * 1e3 + 2e-10 * 1e3)


def test_block_table_sums():
    d = parse_def(DEF)
    inst = {"NAND2X1_2": ("$abc$1", "NAND2X1", "(top)"), "DFFPOSX1_165": ("prng.x_reg", "DFFPOSX1", "prng")}
    pins = [("DFFPOSX1_165", "Q", "results__valid", "output"), ("NAND2X1_2", "A", "results__valid", "input")]

    class Cell:
        def __init__(self, area):
            self.area = area

    rows = block_table(d, inst, pins, {"NAND2X1": (2.4, 10.0), "DFFPOSX1": (9.6, 10.0), "FILL": (0.8, 10.0)},
                       {"NAND2X1": Cell(24.0), "DFFPOSX1": Cell(96.0)})
    assert rows["prng"]["cell_area_um2"] == 96.0 and rows["prng"]["wire_um"] == pytest.approx(17.2)
    assert rows["prng"]["wire_share"] == 1.0 and rows["(top)"]["wire_share"] == 0.0
    assert json.dumps(rows)  # plain JSON
