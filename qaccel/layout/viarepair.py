"""Repairing qrouter's off-grid via opens in the routed DEF, before magic and netgen read it.

Where no routing track crosses a cell pin, qrouter (1.4.71, Debian's) taps the pin off the
track grid: the wire on the pin's layer and the via move with the tap offset. Now and then
the wire leaving the via on the other layer still starts at the on-grid point. When the offset
is larger than half the via's pad plus half a wire (0.20 + 0.15 = 0.35 um for OSU018's M2_M1
and 0.3 um routes) the pad and that wire no longer touch: the net is open (netgen: one net
more in the layout than in the netlist) and magic finds the lone pad too small and too close
to the wire (metal2 area and spacing errors). It happened once in the learner's 28,000 nets
(docs/choices.md); the smaller layouts never showed it.

:func:`repair_offset_vias` puts such a via back on the grid point where the next wire starts
and turns the offset into a jog at the pin end of the lower path (the form qrouter itself
writes for small offsets); when that path is not one straight wire, it extends the next wire
to the via instead. Every repair is returned, so the report can name it; magic's DRC and
netgen's LVS run afterwards on the repaired DEF as on any other, so a repair that did not
help is still caught.
"""

import re
from dataclasses import dataclass

#: Half the metal pad of a via, half a route's width, µm (OSU018: M2_M1 pad 0.4 µm, routes 0.3 µm).
PAD_HALF_UM, WIRE_HALF_UM = 0.20, 0.15
#: Offsets at or beyond one routing track (0.8 µm) are not tap offsets: left alone.
TRACK_UM = 0.8

_POINT = re.compile(r"\(\s*(\S+)\s+(\S+)\s*\)")
_VIA = re.compile(r"M(\d)_M(\d)$")


@dataclass(frozen=True)
class ViaRepair:
    """One repaired open: the net, the via, where it was and where the next wire started (µm)."""

    net: str
    via: str
    via_um: tuple
    wire_um: tuple
    how: str          # "jog" (via back on the grid) or "extend" (the next wire to the via)


def _parse_path(text):
    """``'metal1 ( x y ) ( x * ) M2_M1'`` -> ``(layer, [points], via or None)``."""
    layer = text.split()[0]
    points, x, y = [], None, None
    for a, b in _POINT.findall(text):
        x = x if a == "*" else int(a)
        y = y if b == "*" else int(b)
        points.append((x, y))
    tail = text[text.rfind(")") + 1:].split() if ")" in text else text.split()[1:]
    return layer, points, (tail[0] if tail else None)


def _format_path(layer, points, via):
    out, (px, py) = [f"{layer} ( {points[0][0]} {points[0][1]} )"], points[0]
    for x, y in points[1:]:
        out.append(f"( {x} * )" if y == py else f"( * {y} )" if x == px else f"( {x} {y} )")
        px, py = x, y
    return " ".join(out) + (f" {via} " if via else " ")


def repair_offset_vias(text):
    """DEF ``text`` with every off-grid via open repaired; return ``(new text, [ViaRepair])``.
    A DEF without one comes back unchanged (the same string)."""
    units = int(re.search(r"UNITS\s+DISTANCE\s+MICRONS\s+(\d+)", text).group(1))
    touch = round((PAD_HALF_UM + WIRE_HALF_UM) * units)
    track = round(TRACK_UM * units)
    start, end = text.index("\nNETS "), text.index("\nEND NETS")
    nets = text[start:end].split("\n- ")
    repairs = []
    for k, block in enumerate(nets[1:], 1):
        if "+ ROUTED" not in block:
            continue
        head, body = block.split("+ ROUTED", 1)
        close = ";" if body.rstrip().endswith(";") else ""
        paths = [_parse_path(p) for p in re.split(r"\n\s*NEW ", body.rstrip().rstrip(";"))]
        changed = False
        for i in range(len(paths) - 1):
            layer1, p1, via = paths[i]
            layer2, p2, via2 = paths[i + 1]
            m = _VIA.match(via or "")
            if not m or not p1 or not p2:
                continue
            (vx, vy), (sx, sy) = p1[-1], p2[0]
            if (vx, vy) == (sx, sy) or (vx != sx and vy != sy):
                continue
            upper, lower = f"metal{m.group(1)}", f"metal{m.group(2)}"
            if layer2 != {lower: upper, upper: lower}.get(layer1):
                continue                  # a new branch, not the wire leaving this via
            offset = max(abs(vx - sx), abs(vy - sy))
            if offset <= touch or offset >= track:
                continue                  # pad and wire overlap, or not a tap offset
            straight = len(p1) >= 2 and (all(y == vy for _, y in p1) if vx == sx else all(x == vx for x, _ in p1))
            if straight:                  # a jog at the pin end, the via back on the grid
                x0, y0 = p1[0]
                paths[i] = (layer1, [p1[0], (x0, sy) if vx == sx else (sx, y0), (sx, sy)], via)
            else:                         # the next wire extended to the via
                paths[i + 1] = (layer2, [(vx, vy)] + p2, via2)
            repairs.append(ViaRepair(head.split()[0], via, (vx / units, vy / units), (sx / units, sy / units),
                                     "jog" if straight else "extend"))
            changed = True
        if changed:
            nets[k] = head + "+ ROUTED " + "\n  NEW ".join(_format_path(*p) for p in paths) + close
    if not repairs:
        return text, []
    return text[:start] + "\n- ".join(nets) + text[end:], repairs
