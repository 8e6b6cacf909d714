"""LVS: netgen compares the netlist magic extracted from the layout with the synthesised netlist.

The schematic side is qaccel's own netlist (the BLIF that was placed, written as SPICE by qflow's
``blif2BSpice`` with the OSU018 cell subcircuits), not a netlist qflow rewrote along the way.
netgen runs as qflow's ``lvs.sh`` runs it (``netgen -batch lvs "layout.spice TOP"
"schematic.spc TOP" osu018_setup.tcl comp.out -json -blackbox``; the setup file ignores the
``FILL`` cells and lets equivalent cell pins permute), and :func:`count_lvs` counts the errors
of ``comp.json`` as qflow's ``count_lvs.py`` does: for the top cell, differences in the device
count per cell type and in the net count, unmatched nets and devices, pin mismatches; property
errors of every cell.
"""

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from ..tools import require, run_tool
from .qflow import GND, VDD, tech_file


@dataclass
class LvsResult:
    """``errors`` = the sum of the other counts; ``match`` is netgen's own verdict line."""

    tool: str
    errors: int
    net_count_difference: int
    device_count_difference: int
    unmatched_nets: int
    unmatched_devices: int
    pin_mismatches: int
    property_errors: int
    layout_devices: int | None
    schematic_devices: int | None
    match: str
    details: list = field(default_factory=list)

    @property
    def first(self):
        """A sentence naming the first mismatch, or None when clean."""
        return self.details[0] if self.details else None


def _pairs(entry):
    """netgen lists one value per circuit, or a single one when both agree."""
    return (entry[0], entry[1]) if len(entry) > 1 else (entry[0], entry[0])


def count_lvs(records, verdict=""):
    """An :class:`LvsResult` from netgen's ``comp.json`` (a list of cell records, the top last)."""
    if not records:
        raise UserError("netgen's comp.json is empty")
    top = records[-1]
    details, devdiff, netdiff, pinfail = [], 0, 0, 0
    n1 = n2 = None
    if "devices" in top:
        d1, d2 = _pairs(top["devices"])
        c1, c2 = dict((t, n) for t, n in d1), dict((t, n) for t, n in d2)
        n1, n2 = sum(c1.values()), sum(c2.values())
        for t in sorted(set(c1) | set(c2)):
            diff = abs(c1.get(t, 0) - c2.get(t, 0))
            if diff:
                devdiff += diff
                details.append(f"{t}: {c1.get(t, 0)} in the layout, {c2.get(t, 0)} in the netlist")
    if "nets" in top:
        a, b = _pairs(top["nets"])
        netdiff = abs(a - b)
        if netdiff:
            details.append(f"nets: {a} in the layout, {b} in the netlist")
    badnets, badelements = top.get("badnets", []), top.get("badelements", [])
    for what, items in (("unmatched net", badnets), ("unmatched device", badelements)):
        for item in items[:3]:
            details.append(f"{what} {json.dumps(item)[:200]}")
    if "pins" in top:
        p1, p2 = _pairs(top["pins"])
        for a, b in zip(p1, p2):
            if re.sub("!$", "", str(a).lower()) != re.sub("!$", "", str(b).lower()):
                pinfail += 1
                details.append(f"pin {a} (layout) vs {b} (netlist)")
    props = sum(len(r.get("properties", [])) for r in records)
    return LvsResult(tool="netgen", errors=devdiff + netdiff + len(badnets) + len(badelements) + pinfail + props,
                     net_count_difference=netdiff, device_count_difference=devdiff, unmatched_nets=len(badnets),
                     unmatched_devices=len(badelements), pin_mismatches=pinfail, property_errors=props,
                     layout_devices=n1, schematic_devices=n2, match=verdict, details=details)


def schematic_netlist(blif, out):
    """The SPICE netlist of ``blif`` (qflow's ``blif2BSpice`` with the OSU018 subcircuits) at ``out``."""
    run = run_tool(["blif2BSpice", "-i", "-p", VDD, "-g", GND, "-l", tech_file("osu018_stdcells.sp"), Path(blif).resolve()],
                   Path(out).parent, log_path=Path(out).with_suffix(".blif2bspice.log"))
    Path(out).write_text(run.output)
    return Path(out)


def run_lvs(layout_spice, schematic_spc, top, workdir, timeout=3600):
    """netgen on the two netlists in ``workdir``; return the :class:`LvsResult` (``comp.out`` and
    ``comp.json`` stay there)."""
    require("netgen-lvs")
    workdir = Path(workdir)
    for f in ("comp.out", "comp.json"):
        (workdir / f).unlink(missing_ok=True)
    run = run_tool(["netgen-lvs", "-batch", "lvs", f"{Path(layout_spice).resolve()} {top}",
                    f"{Path(schematic_spc).resolve()} {top}", tech_file("osu018_setup.tcl"), "comp.out",
                    "-json", "-blackbox"], workdir, log_path=workdir / "netgen.log", timeout=timeout)
    try:
        records = json.loads((workdir / "comp.json").read_text())
    except (OSError, ValueError) as err:
        raise UserError(f"netgen wrote no readable comp.json ({err}); see {run.log_path}") from None
    verdict = next((ln.strip() for ln in run.output.splitlines() if ln.strip().startswith("Result:")), "")
    return count_lvs(records, verdict)
