"""Running qflow's own stage scripts on qaccel's netlist.

qflow (Debian package ``qflow``) is a tcsh driver around the open tools: its ``placement.sh``
runs ``blif2cel.tcl`` -> GrayWolf -> ``place2def.tcl`` (rows, fill, the DEF) ->
``addspacers.tcl`` (power stripes, the straight right edge) -> ``arrangepins.tcl`` (pins on
the die edge) and writes qrouter's configuration; its ``router.sh`` runs qrouter and
``annotate.tcl`` (fill cells into the netlists). Those recipes are used as they are: a
:class:`QflowProject` lays out the folders qflow expects (``source/``, ``synthesis/``,
``layout/``, ``log/``) around qaccel's own BLIF -- qflow's synthesis step is never run, so the
design placed is the one ``qaccel synth`` reported -- and :meth:`QflowProject.stage` runs one
stage (``qflow place TOP``, ``qflow route TOP``) with its log.

Settings a chip designer chooses, written into the project (``project_vars.sh``, ``TOP.par``):

- core aspect ratio (GrayWolf ``TWMC*chip.aspect.ratio``, height / width): 1.0, a square die;
- placement density (``initial_density``: qflow's ``decongest.tcl`` pads the rows with fill
  cells so that cells take this fraction of the row area): :data:`DEFAULT_DENSITY`, 0.7 (None:
  GrayWolf's own packing);
- routing layers: all six metal layers of the OSU018 LEF (qflow's default), power on the
  rails of every row and vertical stripes (``addspacers.tcl -stripe 2.0 50.0 PG``, the tech default).
"""

import re
import shutil
from pathlib import Path

from ..errors import UserError
from ..tools import require, run_tool

#: The qflow technology and where Debian's qflow-tech-osu018 puts it.
TECH = "osu018"
TECH_DIR = Path("/usr/share/qflow/tech/osu018")
#: Power and ground net names of the OSU018 LEF (qflow's getpowerground.tcl finds the same).
VDD, GND = "vdd", "gnd"
#: Core aspect ratio (height / width) given to GrayWolf.
ASPECT_RATIO = 1.0
#: Placement density (qflow ``initial_density``) by default. At GrayWolf's own packing (about 94 %
#: here) qrouter left two metal1 minimum-area DRC errors and an LVS short on a 2x2 design (the
#: thesis4x4 top happened to route clean); at 0.7 both route clean, and thesis4x4's post-route Fmax
#: is 165.8 MHz against 158.2 at the packing (shorter detours), its core 66 % used (0.084 mm² die).
DEFAULT_DENSITY = 0.7


def tech_file(name):
    """A file of the OSU018 technology folder; a missing one names the package."""
    path = TECH_DIR / name
    if not path.is_file():
        raise UserError(f"{path} not found: install the Debian package qflow-tech-osu018 "
                        "(apt-get install qflow-tech-osu018)")
    return path


class QflowProject:
    """A qflow project folder for design ``top`` in ``root`` (created).

    ``density`` is qflow's ``initial_density`` (None: not set); ``aspect`` the core aspect ratio.
    """

    def __init__(self, root, top, density=None, aspect=ASPECT_RATIO):
        self.root, self.top = Path(root).resolve(), top
        self.density, self.aspect = density, aspect
        for sub in ("source", "synthesis", "layout", "log"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    @property
    def synthesis(self):
        return self.root / "synthesis"

    @property
    def layout(self):
        return self.root / "layout"

    @property
    def log(self):
        return self.root / "log"

    def file(self, suffix, where="layout"):
        """``<where>/TOP<suffix>`` (``file(".def")`` is the layout's DEF)."""
        return self.root / where / f"{self.top}{suffix}"

    def set_up(self, blif, verilog):
        """Put qaccel's netlist where qflow's synthesis step would have left it and write the settings:
        ``synthesis/TOP.blif`` and ``_powerground``, ``source/TOP.v`` (qflow looks for the module
        there), ``project_vars.sh``, ``layout/TOP.par``."""
        require("qflow")
        shutil.copyfile(blif, self.file(".blif", "synthesis"))
        shutil.copyfile(verilog, self.file(".v", "source"))
        self.file("_powerground", "synthesis").write_text(f'set vddnet="{VDD}"\nset gndnet="{GND}"\n')
        (self.log / "synth.log").write_text("qaccel: the netlist is qaccel's own synthesis (qaccel synth); "
                                            "qflow's synthesis step was not run\n")
        lines = ["#!/usr/bin/tcsh -f", "# qaccel layout settings (see qaccel/layout/qflow.py)"]
        if self.density is not None:
            lines.append(f"set initial_density = {self.density}")
        (self.root / "project_vars.sh").write_text("\n".join(lines) + "\n")
        # qflow writes qflow_vars.sh and copies the tech .par on its first call; then ours replaces it.
        self.stage(None)
        par = tech_file(f"{TECH}.par").read_text()
        par, n = re.subn(r"(TWMC\*chip\.aspect\.ratio\s*:\s*)[0-9.]+", rf"\g<1>{self.aspect}", par)
        if n != 1:
            raise UserError(f"{TECH_DIR / (TECH + '.par')}: no TWMC*chip.aspect.ratio line to set")
        self.file(".par").write_text(par)

    def stage(self, name, timeout=3600):
        """Run ``qflow -T osu018 NAME TOP`` in the project (None: set the project up only); return the
        :class:`~qaccel.tools.ToolRun`. A stage that stops with qflow's "error condition" raises."""
        argv = ["qflow", "-T", TECH] + ([name] if name else []) + [self.top]
        log = self.log / f"qflow_{name or 'setup'}.console.log"
        try:
            run = run_tool(argv, self.root, log_path=log, timeout=timeout)
        except UserError as err:
            raise UserError(f"qflow {name}: {err}") from None
        if name:
            stage_log = self.log / {"place": "place.log", "route": "route.log"}.get(name, f"{name}.log")
            text = stage_log.read_text(errors="replace") if stage_log.exists() else run.output
            if "error condition" in text or "Premature exit" in text:
                first = next((ln for ln in text.splitlines() if "fail" in ln.lower() or "error" in ln.lower()),
                             "see the log")
                raise UserError(f"qflow {name} stopped: {first.strip()} (log {stage_log})")
        return run
