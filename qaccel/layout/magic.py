"""magic on the routed DEF: the layout (``TOP.mag``), its GDS, the extracted netlist for LVS, and
the DRC count with the rule and place of every violation.

One batch run (``magic -dnull -noconsole``, the OSU018 ``.magicrc``: tech SCN6M_SUBM.10)
does what qflow's ``migrate.sh``, ``drc.sh`` and ``gdsii.sh`` do, with their commands: ``lef
read`` the cells, ``def read`` the routed design, ``writeall``; ``extract all`` and
``ext2spice`` (hierarchical, cells as black boxes, no parasitic R or C: the netlist LVS
compares); ``gds write``; ``drc check`` on the whole top cell, then ``drc listall why`` for
the rule and boxes of every error. The cells are the LEF abstracts (pins and obstructions):
Debian's qflow-tech-osu018 ships no GDS of the OSU018 cells (qflow's ``gdsfile``), so the GDS
holds the routing, the power grid and the cells' abstract views, not their transistors, and
the DRC checks the wires against each other and against the cells' pins and obstructions.

magic prints ``QACCEL-DRC <rule> | <count> | <first box>`` lines and ``QACCEL-DRC-TOTAL n``;
:func:`parse_drc` reads them (boxes in magic's internal units, lambda = 0.1 µm here).
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from ..tools import require, run_tool
from .qflow import tech_file

#: µm per magic internal unit for SCN6M_SUBM.10 (lambda 0.1 µm, scale factor 1).
MAGIC_UNIT_UM = 0.1


@dataclass
class DrcViolation:
    rule: str
    count: int
    first_box_um: tuple  # (x1, y1, x2, y2)


@dataclass
class DrcResult:
    tool: str
    errors: int
    violations: list = field(default_factory=list)  # of DrcViolation
    cells: str = "LEF abstract views"

    @property
    def first(self):
        """A sentence naming the first violation, or None."""
        if not self.violations:
            return None
        v = self.violations[0]
        return f"{v.rule} ({v.count}x, first at {v.first_box_um} µm)"


def magic_script(top, lef):
    """The batch script: layout, extraction for LVS, GDS, DRC report."""
    return f"""\
# qaccel: routed DEF -> magic layout, SPICE extraction, GDS, DRC (qflow's migrate/drc/gdsii recipes)
drc off
box 0 0 0 0
snap int
lef read {lef}
def read {top}
load {top}
select top cell
writeall force {top}
expand
extract all
ext2spice hierarchy on
ext2spice format ngspice
ext2spice scale off
ext2spice renumber off
ext2spice cthresh infinite
ext2spice rthresh infinite
ext2spice blackbox on
ext2spice subcircuit top auto
ext2spice global off
ext2spice
gds write {top}
drc on
select top cell
drc check
drc catchup
set total [drc list count total]
foreach {{why boxes}} [drc listall why] {{
    puts "QACCEL-DRC $why | [llength $boxes] | [lindex $boxes 0]"
}}
puts "QACCEL-DRC-TOTAL $total"
quit -noprompt
"""


def parse_drc(text):
    """The :class:`DrcResult` of the script's output; a missing total is a :class:`UserError`."""
    total = re.search(r"^QACCEL-DRC-TOTAL\s+(\d+)", text, re.M)
    if not total:
        raise UserError("magic printed no DRC total (the run stopped early)")
    out = []
    for m in re.finditer(r"^QACCEL-DRC (.*?) \| (\d+) \| ([-\d ]*)$", text, re.M):
        box = tuple(round(int(v) * MAGIC_UNIT_UM, 3) for v in m.group(3).split()) if m.group(3).strip() else ()
        out.append(DrcViolation(m.group(1).strip(), int(m.group(2)), box))
    out.sort(key=lambda v: -v.count)
    return DrcResult(tool="magic", errors=int(total.group(1)), violations=out)


def run_magic(layout_dir, top, timeout=3600):
    """Run :func:`magic_script` in ``layout_dir`` (which holds ``TOP.def``); return
    (:class:`DrcResult`, the run). Writes ``TOP.mag``, ``TOP.spice``, ``TOP.gds``."""
    require("magic")
    layout_dir = Path(layout_dir)
    script = layout_dir / "qaccel_magic.tcl"
    script.write_text(magic_script(top, tech_file("osu018_stdcells.lef")))
    run = run_tool(["magic", "-dnull", "-noconsole", "-rcfile", tech_file("osu018.magicrc"), script.name],
                   layout_dir, log_path=layout_dir / "magic.log", timeout=timeout)
    for suffix in (".mag", ".spice", ".gds"):
        if not (layout_dir / f"{top}{suffix}").is_file():
            raise UserError(f"magic wrote no {top}{suffix}; see {run.log_path}")
    for ext in layout_dir.glob("*.ext"):
        ext.unlink()
    return parse_drc(run.output), run
