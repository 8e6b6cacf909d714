"""Lengthening the I/O pins of the placed DEF before routing, so that they meet the metal
minimum-area rule.

``arrangepins.tcl`` gives every pin a 0.3 x 0.3 µm square (0.09 µm²) on the die edge. Where
qrouter reaches a pin from another layer it drops a via on it, and the pin's metal is then the
via's landing pad and that square only: magic's DRC (SCN6M_SUBM, "Metal2 area < 20", i.e.
0.2 µm² at 0.1 µm per lambda) flags it. :func:`lengthen_pins` stretches every signal pin
across the margin between the die edge and the core (away from the edge, perpendicular to it)
to :data:`PIN_LENGTH_UM` (0.3 x 1.2 µm = 0.36 µm²); the power pins are left alone. The pins
stay outside the core, so nothing else moves.
"""

import re

#: Length of a signal pin after :func:`lengthen_pins`, µm.
PIN_LENGTH_UM = 1.2

_PIN = re.compile(r"(-\s+(\S+)\s+\+\s+NET\s+\S+\s*(?:\+\s*DIRECTION\s+\w+\s*)?(?:\+\s*USE\s+\w+\s*)?"
                  r"\+\s*LAYER\s+\S+\s*)\(\s*(-?\d+)\s+(-?\d+)\s*\)\s*\(\s*(-?\d+)\s+(-?\d+)\s*\)"
                  r"(\s*\+\s*(?:PLACED|FIXED)\s*\(\s*(-?\d+)\s+(-?\d+)\s*\)\s*\w+)")


def lengthen_pins(text, skip=("vdd", "gnd")):
    """DEF ``text`` with each signal pin's rectangle grown to :data:`PIN_LENGTH_UM` away from the
    nearest die edge; return ``(new text, pins changed)``."""
    units = int(re.search(r"UNITS\s+DISTANCE\s+MICRONS\s+(\d+)", text).group(1))
    die = [int(v) for v in re.search(r"DIEAREA\s*\(\s*(-?\d+)\s+(-?\d+)\s*\)\s*\(\s*(-?\d+)\s+(-?\d+)\s*\)",
                                     text).groups()]
    length = round(PIN_LENGTH_UM * units)
    changed = 0

    def grow(m):
        nonlocal changed
        if m.group(2) in skip:
            return m.group(0)
        x1, y1, x2, y2 = (int(m.group(k)) for k in (3, 4, 5, 6))
        px, py = int(m.group(8)), int(m.group(9))
        # distance from the pin's centre to each die edge: left, bottom, right, top
        edges = [px - die[0], py - die[1], die[2] - px, die[3] - py]
        edge = edges.index(min(edges))
        if edge == 0:
            x1, x2 = die[0] - px, die[0] - px + length
        elif edge == 2:
            x1, x2 = die[2] - px - length, die[2] - px
        elif edge == 1:
            y1, y2 = die[1] - py, die[1] - py + length
        else:
            y1, y2 = die[3] - py - length, die[3] - py
        changed += 1
        return f"{m.group(1)}( {x1} {y1} ) ( {x2} {y2} ){m.group(7)}"

    out = re.sub(r"^PINS\s+\d+\s*;.*?^END\s+PINS", lambda sec: _PIN.sub(grow, sec.group(0)), text,
                 flags=re.S | re.M)
    return out, changed
