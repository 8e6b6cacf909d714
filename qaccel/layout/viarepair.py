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

#: The via this repair knows: qrouter's taps are metal1 pins reached from metal2 (OSU018's M2_M1:
#: pad 0.4 µm, so half 0.20 µm; routes 0.3 µm wide, half 0.15 µm; metal2 tracks 0.8 µm apart).
VIA, LOWER, UPPER = "M2_M1", "metal1", "metal2"
PAD_HALF_UM, WIRE_HALF_UM, TRACK_UM = 0.20, 0.15, 0.8

#: A path: ``LAYER ( x y ) ( x|* y|* ) ... [VIA]``, coordinates integers or ``*``, nothing else.
_PATH = re.compile(r"^(metal\d)((?:\s+\(\s*(?:-?\d+|\*)\s+(?:-?\d+|\*)\s*\))+)(?:\s+(\w+))?\s*$")
_POINT = re.compile(r"\(\s*(-?\d+|\*)\s+(-?\d+|\*)\s*\)")


@dataclass(frozen=True)
class ViaRepair:
    """One repaired open: the net, the via, where it was and where the next wire started (µm)."""

    net: str
    via: str
    via_um: tuple
    wire_um: tuple
    how: str          # "jog" (via back on the grid) or "extend" (the next wire to the via)


def _parse_path(text):
    """``'metal1 ( x y ) ( x * ) M2_M1'`` -> ``(layer, [points], via or None)``; None for any other form
    (extensions, orientations, a NEW inside the text, ...), which is then left alone."""
    m = _PATH.match(text.strip())
    if not m:
        return None
    points, x, y = [], None, None
    for a, b in _POINT.findall(m.group(2)):
        if (a == "*" and x is None) or (b == "*" and y is None):
            return None
        x = x if a == "*" else int(a)
        y = y if b == "*" else int(b)
        points.append((x, y))
    return m.group(1), points, m.group(3)


def _format_path(layer, points, via):
    out, (px, py) = [f"{layer} ( {points[0][0]} {points[0][1]} )"], points[0]
    for x, y in points[1:]:
        out.append(f"( {x} * )" if y == py else f"( * {y} )" if x == px else f"( {x} {y} )")
        px, py = x, y
    return " ".join(out) + (f" {via} " if via else " ")


def _covers(points, p):
    """A path of axis-parallel segments through ``points`` passes through point ``p``."""
    if len(points) == 1:
        return points[0] == p
    for (x1, y1), (x2, y2) in zip(points, points[1:]):
        if min(x1, x2) <= p[0] <= max(x1, x2) and min(y1, y2) <= p[1] <= max(y1, y2):
            return True
    return False


def repair_offset_vias(text):
    """DEF ``text`` with every off-grid via open repaired; return ``(new text, [ViaRepair])``.

    Only a net whose ``+ ROUTED`` body is plain paths (one ``+ ROUTED``, no other ``+`` attribute,
    every path of the simple form) is looked at, and only the path a repair changes is
    rewritten; a DEF without a repair comes back unchanged (the same string). A via counts as open
    when the next path (on metal2) starts on the same track line more than half a pad plus half a
    wire away and less than a track, and no other path of the net passes through the via."""
    units = int(re.search(r"UNITS\s+DISTANCE\s+MICRONS\s+(\d+)", text).group(1))
    touch = round((PAD_HALF_UM + WIRE_HALF_UM) * units)
    track = round(TRACK_UM * units)
    start, end = text.index("\nNETS "), text.index("\nEND NETS")
    nets = text[start:end].split("\n- ")
    repairs = []
    for k, block in enumerate(nets[1:], 1):
        if block.count("+ ROUTED") != 1:
            continue
        head, body = block.split("+ ROUTED", 1)
        if "+" in body or not body.rstrip().endswith(";"):
            continue                      # another attribute after the routes: not touched
        texts = re.split(r"\n\s*NEW ", body.rstrip()[:-1])
        paths = [_parse_path(t) for t in texts]
        if any(p is None for p in paths):
            continue
        changed = set()
        for i in range(len(paths) - 1):
            layer1, p1, via = paths[i]
            layer2, p2, _ = paths[i + 1]
            if via != VIA or (layer1, layer2) != (LOWER, UPPER):
                continue
            (vx, vy), (sx, sy) = p1[-1], p2[0]
            if (vx, vy) == (sx, sy) or (vx != sx and vy != sy):
                continue
            offset = max(abs(vx - sx), abs(vy - sy))
            if offset <= touch or offset >= track:
                continue                  # pad and wire overlap, or not a tap offset
            if any(_covers(q[1], (vx, vy)) for j, q in enumerate(paths) if j != i and q[0] == UPPER):
                continue                  # metal2 reaches the via after all (this wire or another)
            straight = len(p1) >= 2 and (all(y == vy for _, y in p1) if vx == sx else all(x == vx for x, _ in p1))
            if straight and max(abs(p1[0][0] - vx), abs(p1[0][1] - vy)) <= 2 * track:
                x0, y0 = p1[0]            # a short tap: a jog at its pin end, the via back on the grid
                paths[i] = (layer1, [p1[0], (x0, sy) if vx == sx else (sx, y0), (sx, sy)], via)
                how = "jog"
                changed.add(i)
            else:                         # the next wire extended to the via
                paths[i + 1] = (layer2, [(vx, vy)] + p2, paths[i + 1][2])
                how = "extend"
                changed.add(i + 1)
            repairs.append(ViaRepair(head.split()[0], via, (vx / units, vy / units), (sx / units, sy / units), how))
        if changed:
            texts = [t[:len(t) - len(t.lstrip())] + _format_path(*paths[j]) if j in changed else t
                     for j, t in enumerate(texts)]
            nets[k] = head + "+ ROUTED" + "\n  NEW ".join(texts) + ";"
    if not repairs:
        return text, []
    return text[:start] + "\n- ".join(nets) + text[end:], repairs
