"""Parasitics of the routed wires: qrouter's RC trees written as SPEF for OpenSTA.

After routing, qrouter (``qrouter::standard_route``, qflow's ``router.sh``) writes ``TOP.rc``:
per net, the RC tree of its routed wires, extracted from the route geometry with the LEF's
per-layer sheet resistance (``RESISTANCE RPERSQ``), area and edge capacitance
(``CAPACITANCE CPERSQDIST``, ``EDGECAPACITANCE``) and via resistance (qrouter's delays.c).
One line per net::

    NET n_drivers DRIVER n_receivers ( R C [PIN] [, ( R C ... )]... )

where each ``( R C ...)`` is a wire section from its parent point (the driver for the
outermost) to a point that is a receiver pin (``INST/PIN``, ``PIN/port`` for a top-level port)
or a branch point; R in ohm, C in pF. qflow turns this file into SDF with ``rc2dly``;
:func:`write_spef` writes it as SPEF instead (IEEE 1481), so that OpenSTA computes the wire
delays itself and, for power, the switching energy of the wire capacitance: each section is a
resistor between its two end nodes with half its capacitance at each end (a pi section).
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError


@dataclass
class RcNode:
    """One wire section: ``res`` ohm, ``cap`` pF, the pin at its far end (or None) and its branches."""

    res: float
    cap: float
    pin: str | None = None
    children: list = field(default_factory=list)


@dataclass
class RcNet:
    name: str
    driver: str
    receivers: int
    sections: list  # of RcNode, from the driver

    def nodes(self):
        """Every section of the tree, depth first."""
        stack, out = list(self.sections), []
        while stack:
            n = stack.pop()
            out.append(n)
            stack.extend(n.children)
        return out

    @property
    def cap_pf(self):
        return sum(n.cap for n in self.nodes())

    @property
    def res_ohm(self):
        return sum(n.res for n in self.nodes())


def _tree(tokens, i):
    """Parse ``( R C items )`` at ``tokens[i]``; return (RcNode, index after it)."""
    if tokens[i] != "(":
        raise ValueError(f"expected '(' at token {i}, got {tokens[i]!r}")
    node = RcNode(float(tokens[i + 1]), float(tokens[i + 2]))
    i += 3
    while tokens[i] != ")":
        t = tokens[i]
        if t == "(":
            child, i = _tree(tokens, i)
            node.children.append(child)
            continue
        if t != ",":
            node.pin = t
        i += 1
    return node, i + 1


def parse_rc_line(line):
    """The :class:`RcNet` of one line of qrouter's RC file."""
    tokens = line.replace("(", " ( ").replace(")", " ) ").replace(",", " , ").split()
    name, _, driver, receivers = tokens[:4]
    sections, i = [], 4
    while i < len(tokens):
        node, i = _tree(tokens, i)
        sections.append(node)
    return RcNet(name, driver, int(receivers), sections)


def parse_rc(text):
    """``[RcNet]`` of qrouter's RC file text; a malformed line is a :class:`UserError`."""
    nets = []
    for k, line in enumerate(text.splitlines(), 1):
        if line.strip():
            try:
                nets.append(parse_rc_line(line))
            except (ValueError, IndexError) as err:
                raise UserError(f"qrouter RC file line {k}: cannot read it ({err})") from None
    return nets


def _spef_pin(pin):
    """``INST/PIN`` -> ``INST:PIN``; ``PIN/port`` -> ``port``."""
    inst, _, p = pin.rpartition("/")
    return p if inst == "PIN" else f"{inst}:{p}"


def _escape(name):
    return re.sub(r"([^\w\[\]/:.])", r"\\\1", name)


def spef_text(nets, top, inputs, outputs):
    """SPEF of ``nets`` for design ``top`` with its port names."""
    out = ['*SPEF "IEEE 1481-1998"', f'*DESIGN "{top}"', '*DATE "qaccel"', '*VENDOR "qaccel"',
           '*PROGRAM "qaccel.layout.spef (qrouter RC trees)"', '*VERSION "1"', '*DESIGN_FLOW "PIN_CAP NONE"',
           "*DIVIDER /", "*DELIMITER :", "*BUS_DELIMITER [ ]", "*T_UNIT 1 NS", "*C_UNIT 1 PF", "*R_UNIT 1 OHM",
           "*L_UNIT 1 HENRY", "", "*PORTS"]
    out += [f"{_escape(p)} I" for p in inputs] + [f"{_escape(p)} O" for p in outputs] + [""]
    port_dir = {**{p: "I" for p in inputs}, **{p: "O" for p in outputs}}
    for net in nets:
        name = _escape(net.name)
        caps, res, conn = {}, [], {}
        counter = [0]

        def node_name(section):
            if section.pin is not None:
                return _escape(_spef_pin(section.pin))
            counter[0] += 1
            return f"{name}:{counter[0]}"

        def walk(parent, section):
            here = node_name(section)
            res.append((parent, here, section.res))
            caps[parent] = caps.get(parent, 0.0) + section.cap / 2
            caps[here] = caps.get(here, 0.0) + section.cap / 2
            if section.pin is not None:
                conn[here] = section.pin
            for child in section.children:
                walk(here, child)

        root = _escape(_spef_pin(net.driver))
        conn[root] = net.driver
        for s in net.sections:
            walk(root, s)
        out += [f"*D_NET {name} {net.cap_pf:.6g}", "*CONN"]
        for node, pin in conn.items():
            if pin.startswith("PIN/"):
                port = pin[4:]
                out.append(f"*P {node} {port_dir.get(port, 'B')}")
            else:
                out.append(f"*I {node} {'O' if pin == net.driver else 'I'}")
        out.append("*CAP")
        out += [f"{k} {node} {c:.6g}" for k, (node, c) in enumerate(caps.items(), 1)]
        out.append("*RES")
        out += [f"{k} {a} {b} {r:.6g}" for k, (a, b, r) in enumerate(res, 1)]
        out += ["*END", ""]
    return "\n".join(out) + "\n"


def write_spef(rc_path, spef_path, top, inputs, outputs):
    """``TOP.rc`` -> ``TOP.spef``; return the parsed nets."""
    try:
        nets = parse_rc(Path(rc_path).read_text())
    except OSError as err:
        raise UserError(f"cannot read qrouter's RC file {rc_path} ({err.strerror})") from None
    Path(spef_path).write_text(spef_text(nets, top, inputs, outputs))
    return nets
