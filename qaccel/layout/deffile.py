"""Reading what qaccel needs of a DEF file (as qflow's place2def.tcl and qrouter write it) and
of the standard cells' LEF.

:func:`parse_def` returns a :class:`Def`: the die, the components (placed instances, fill
included), the I/O pins, and the routed wires of the regular nets as straight segments
(:class:`Wire`) and vias; the power stripes of the special nets ``vdd``/``gnd``. Coordinates
are in µm. :func:`lef_macros` reads each macro's ``SIZE`` (µm). Not a general DEF reader: it
reads the subset these two tools write (``UNITS DISTANCE MICRONS``, ``DIEAREA``,
``COMPONENTS ... + PLACED``, ``PINS ... + LAYER ... + PLACED``, ``NETS ... + ROUTED`` with
``NEW`` paths, ``( x y )`` points where ``*`` repeats the previous coordinate, and via names).
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError


@dataclass(frozen=True)
class Wire:
    """A straight routed segment of ``net`` on ``layer`` from (x1, y1) to (x2, y2), µm; ``width``
    in µm for special nets (None: the layer's default)."""

    net: str
    layer: str
    x1: float
    y1: float
    x2: float
    y2: float
    width: float | None = None

    @property
    def length(self):
        return abs(self.x2 - self.x1) + abs(self.y2 - self.y1)


@dataclass
class Component:
    name: str
    macro: str
    x: float
    y: float
    orient: str


@dataclass
class Pin:
    name: str
    net: str
    layer: str
    rect: tuple  # (x1, y1, x2, y2), µm, placed


@dataclass
class Def:
    design: str
    units: int
    die: tuple  # (x1, y1, x2, y2), µm
    components: list = field(default_factory=list)
    pins: list = field(default_factory=list)
    wires: list = field(default_factory=list)   # Wire, regular nets
    vias: list = field(default_factory=list)    # (net, via name, x, y)
    power: list = field(default_factory=list)   # Wire, vdd/gnd special nets (stripes)
    nets: int = 0

    @property
    def die_area_um2(self):
        x1, y1, x2, y2 = self.die
        return (x2 - x1) * (y2 - y1)

    def wirelength_um(self, layer=None):
        """Total length of the routed segments of the regular nets (on ``layer`` only, if given)."""
        return sum(w.length for w in self.wires if layer is None or w.layer == layer)


def _section(text, name):
    m = re.search(rf"^{name}\s+\d+\s*;(.*?)^END\s+{name}", text, re.S | re.M)
    return m.group(1) if m else ""


def _paths(body, net, scale, special=False):
    """Wires and vias of one net's ``+ ROUTED``/``+ FIXED`` text (``NEW``-separated paths)."""
    wires, vias = [], []
    m = re.search(r"\+\s*(?:ROUTED|FIXED|COVER)\s+(.*)", body, re.S)
    if not m:
        return wires, vias
    for path in re.split(r"\bNEW\b", m.group(1)):
        tok = re.findall(r"\(\s*([-\d.*]+)\s+([-\d.*]+)(?:\s+[-\d.]+)?\s*\)|([A-Za-z_][\w.\[\]]*)|([-\d.]+)", path)
        if not tok:
            continue
        layer = tok[0][2]
        width = None
        last = None
        for x, y, word, num in tok[1:]:
            if num and special and width is None and last is None:
                width = float(num) / scale
            elif x:
                px = last[0] if x == "*" else float(x) / scale
                py = last[1] if y == "*" else float(y) / scale
                if last is not None and (px, py) != last:
                    wires.append(Wire(net, layer, last[0], last[1], px, py, width))
                last = (px, py)
            elif word and last is not None and word not in ("SHAPE", "STRIPE", "RING", "FOLLOWPIN"):
                vias.append((net, word, last[0], last[1]))
    return wires, vias


def parse_def(text):
    """The :class:`Def` of DEF ``text``."""
    dm = re.search(r"^DESIGN\s+(\S+)\s*;", text, re.M)
    um = re.search(r"UNITS\s+DISTANCE\s+MICRONS\s+(\d+)", text)
    die = re.search(r"DIEAREA\s*\(\s*([-\d]+)\s+([-\d]+)\s*\)\s*\(\s*([-\d]+)\s+([-\d]+)\s*\)", text)
    if not (dm and um and die):
        raise UserError("DEF: no DESIGN, UNITS DISTANCE MICRONS or DIEAREA statement")
    s = int(um.group(1))
    d = Def(design=dm.group(1), units=s, die=tuple(int(v) / s for v in die.groups()))
    for c in re.finditer(r"^\s*-\s+(\S+)\s+(\S+)\s+\+\s+(?:PLACED|FIXED)\s*\(\s*([-\d]+)\s+([-\d]+)\s*\)\s*(\w+)",
                         _section(text, "COMPONENTS"), re.M):
        d.components.append(Component(c.group(1), c.group(2), int(c.group(3)) / s, int(c.group(4)) / s,
                                      c.group(5)))
    for p in re.finditer(r"^\s*-\s+(\S+)\s+\+\s+NET\s+(\S+)(.*?);", _section(text, "PINS"), re.M | re.S):
        lm = re.search(r"LAYER\s+(\S+)\s*\(\s*([-\d]+)\s+([-\d]+)\s*\)\s*\(\s*([-\d]+)\s+([-\d]+)\s*\)", p.group(3))
        pm = re.search(r"(?:PLACED|FIXED)\s*\(\s*([-\d]+)\s+([-\d]+)\s*\)", p.group(3))
        if lm and pm:
            x, y = int(pm.group(1)), int(pm.group(2))
            r = [int(v) for v in lm.groups()[1:]]
            d.pins.append(Pin(p.group(1), p.group(2), lm.group(1),
                              ((x + r[0]) / s, (y + r[1]) / s, (x + r[2]) / s, (y + r[3]) / s)))
    for n in re.finditer(r"^\s*-\s+(\S+)(.*?);\s*$", _section(text, "NETS"), re.M | re.S):
        d.nets += 1
        wires, vias = _paths(n.group(2), n.group(1), s)
        d.wires += wires
        d.vias += vias
    for n in re.finditer(r"^\s*-\s+(\S+)(.*?);\s*$", _section(text, "SPECIALNETS"), re.M | re.S):
        wires, _ = _paths(n.group(2), n.group(1), s, special=True)
        d.power += [w for w in wires if w.width and w.width >= 1.0]
    return d


def read_def(path):
    """:func:`parse_def` of the file ``path``."""
    try:
        return parse_def(Path(path).read_text(errors="replace"))
    except OSError as err:
        raise UserError(f"cannot read the DEF file {path} ({err.strerror})") from None


def lef_macros(path):
    """``{macro: (width, height)}`` in µm from a LEF file's ``MACRO ... SIZE w BY h``."""
    text = Path(path).read_text(errors="replace")
    return {m.group(1): (float(m.group(2)), float(m.group(3)))
            for m in re.finditer(r"^MACRO\s+(\S+)(?:(?!^END\s).)*?SIZE\s+([\d.]+)\s+BY\s+([\d.]+)", text, re.M | re.S)}
