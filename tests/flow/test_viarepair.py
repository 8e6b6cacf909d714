"""The repair of qrouter's off-grid via opens (qaccel/layout/viarepair.py) on hand-written DEF
routes: the open found in the learner's layout (net n17067, docs/choices.md), routes that must
stay as they are, and the other repair form. The same defect planted in a real routed layout,
where magic and netgen catch it and the repair makes it clean: tests/flow/test_chip_layout.py."""

import pytest

from qaccel.layout.viarepair import ViaRepair, repair_offset_vias


def def_text(*routes):
    nets = "".join(f"- n{i} ( A{i} Y ) ( B{i} A )\n+ ROUTED {r} ;\n" for i, r in enumerate(routes))
    return f"VERSION 5.6 ;\nUNITS DISTANCE MICRONS 100 ;\nNETS {len(routes)} ;\n{nets}END NETS\nEND DESIGN\n"


# the learner's n17067 as qrouter 1.4.71 wrote it: the via 0.45 um above the metal2 wire's start
OPEN = "metal1 ( 13600 57345 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 )"


def test_the_learners_open_is_repaired_with_a_jog():
    text, repairs = repair_offset_vias(def_text(OPEN))
    assert repairs == [ViaRepair("n0", "M2_M1", (134.4, 573.45), (134.4, 573.0), "jog")]
    # by hand: the metal1 tap keeps its pin end, drops 0.45 um onto the grid, the via sits where metal2 starts
    assert "+ ROUTED metal1 ( 13600 57345 ) ( * 57300 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 ) ;" \
        in text
    assert repair_offset_vias(text) == (text, [])      # nothing left to repair


@pytest.mark.parametrize("route", [
    # offsets the pad still covers (0.35 um: pad half 0.20 + wire half 0.15)
    "metal1 ( 13600 57335 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 )",
    # a via and its next wire at the same point
    "metal1 ( 13600 57300 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 )",
    # a track or more away: a new branch of the net, not a tap offset
    "metal1 ( 13600 57380 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 )",
    # the next path is on the via's own lower layer: a branch
    "metal1 ( 13600 57345 ) ( 13440 * ) M2_M1 \n  NEW metal1 ( 13440 57300 ) ( 12000 * )",
    # offset in both coordinates: not the pattern
    "metal1 ( 13600 57345 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13400 57300 ) ( * 56800 )",
    # the metal2 wire goes up through the via: connected
    "metal1 ( 13600 57345 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 58000 )",
    # another metal2 path of the net reaches the via
    OPEN + "\n  NEW metal2 ( 13440 57345 ) ( * 59000 )",
    # the other via and layer order (metal2 into metal3, metal2 down to metal1): not qrouter's tap
    "metal2 ( 13600 57345 ) ( 13440 * ) M3_M2 \n  NEW metal3 ( 13440 57300 ) ( * 56800 )",
    "metal2 ( 13600 57345 ) ( 13440 * ) M2_M1 \n  NEW metal1 ( 13440 57300 ) ( * 56800 )",
    # forms the parser does not know (a point with an extension) or a net with more than its routes
    OPEN.replace("( * 56800 )", "( * 56800 0 )"),
    OPEN + " + USE SIGNAL",
    OPEN + "\n+ ROUTED metal1 ( 100 100 ) ( 900 * )",
])
def test_routes_that_connect_are_left_alone(route):
    text = def_text(route)
    assert repair_offset_vias(text) == (text, [])


def test_only_the_two_paths_around_the_via_are_rewritten():
    other = "metal1 ( 100 200 ) ( 900 * ) M2_M1 \n  NEW metal2 ( 900 200 ) ( * 1000 )"
    text = def_text(OPEN + "\n  NEW metal3   ( 5000 5000 )   ( 6000 * )", other)
    new, repairs = repair_offset_vias(text)
    assert len(repairs) == 1
    assert "NEW metal3   ( 5000 5000 )   ( 6000 * ) ;" in new          # byte for byte
    assert new.replace("( * 57300 ) ", "", 1) == text                  # the jog's point is the only change


def test_a_long_straight_wire_into_the_via_is_not_moved_off_its_track():
    long_tap = "metal1 ( 10000 57345 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 )"
    text, repairs = repair_offset_vias(def_text(long_tap))
    assert [r.how for r in repairs] == ["extend"]
    assert "NEW metal2 ( 13440 57345 ) ( * 57300 ) ( * 56800 ) ;" in text


def test_a_bent_tap_gets_the_next_wire_extended_instead():
    bent = "metal1 ( 13600 57600 ) ( * 57345 ) ( 13440 * ) M2_M1 \n  NEW metal2 ( 13440 57300 ) ( * 56800 )"
    text, repairs = repair_offset_vias(def_text(OPEN, bent))
    assert [(r.net, r.how) for r in repairs] == [("n0", "jog"), ("n1", "extend")]
    assert ("+ ROUTED metal1 ( 13600 57600 ) ( * 57345 ) ( 13440 * ) M2_M1 \n"
            "  NEW metal2 ( 13440 57345 ) ( * 57300 ) ( * 56800 ) ;") in text
