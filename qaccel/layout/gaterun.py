"""The gate-level run whose switching activity the power analysis uses: the laid-out netlist (the
placed BLIF as Verilog, instance names as in the DEF) under Icarus with the OSU018 cell models,
through the project's own testbench (the ``gate`` backend's, :mod:`qaccel.backends.iverilog.inference`, or the
gate learning backend's, :mod:`qaccel.backends.iverilog.learner`), plus :func:`qaccel.layout.vcd.dump_module`.

Its records are compared with the reference model, so the activity is that of a run known to be
correct, on exactly the netlist that was placed, routed and checked by LVS.
"""

import time
from dataclasses import dataclass
from pathlib import Path

from qaccel.backends.iverilog import learner as learn_verilog
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.backends.iverilog.inference import check_port_widths, parse_output, plusargs
from qaccel.runs.inference import first_difference, run_model
from ..tools import require, run_tool
from qaccel.backends.verilog import write_verilog
from .vcd import activity, dump_module


@dataclass
class GateRun:
    """What the run was (``description``), its records against the model, its cycles and steps,
    and the :class:`~qaccel.layout.vcd.Activity` of its VCD."""

    description: str
    episodes: int
    cycles: int
    steps: int
    equal_to_model: bool
    difference: str | None
    vcd: str
    vcd_cycles: int
    seconds: float
    activity: object = None

    @property
    def steps_per_cycle(self):
        return self.steps / self.cycles if self.cycles else None


def _icarus(sources, tb, workdir, args):
    require("vvp")
    (Path(workdir) / "qaccel_vcd.v").write_text(dump_module(tb))
    run_tool(["iverilog", "-g2012", "-o", "layout_gate.vvp", "-s", tb, "-s", "qaccel_vcd"]
             + [str(s) for s in sources] + ["qaccel_vcd.v"], workdir, log_path=Path(workdir) / "compile.log")
    return run_tool(["vvp", "-n", "layout_gate.vvp"] + args, workdir, log_path=Path(workdir) / "run.log",
                    timeout=24 * 3600).output


def _finish(description, episodes, cycles, steps, diff, workdir, t0):
    act = activity(Path(workdir) / "activity.vcd")
    return GateRun(description=description, episodes=episodes, cycles=cycles, steps=steps,
                   equal_to_model=diff is None, difference=diff, vcd=str(Path(workdir) / "activity.vcd"),
                   vcd_cycles=act.cycles, seconds=round(time.monotonic() - t0, 3), activity=act)


def inference_run(image, grid, q, run, netlist, workdir, description):
    """``run`` (a RunConfig) of the accelerator for ``image`` (``pack(grid, q)``) on ``netlist``."""
    t0 = time.monotonic()
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    check_port_widths(netlist, run)
    paths = write_verilog(image, run, workdir, design=False)
    out = _icarus([paths["tb"].name, Path(netlist).resolve(), require("osu018-verilog")], "tb_qaccel", workdir,
                  plusargs(grid.start, run, load=True))
    records, cycles = parse_output(out, run, "gate-level run of the layout netlist")
    diff = first_difference(records, run_model(grid, q, run))
    return _finish(description, run.episodes, cycles, sum(r.steps for r in records), diff, workdir, t0)


def learner_run(grid, cfg, netlist, workdir, description):
    """The learning run ``cfg`` of the learner on ``netlist`` (from an all-zero table)."""
    t0 = time.monotonic()
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    learn_verilog.check_netlist_ports(netlist, grid, cfg)
    paths = learn_verilog.write_learner_verilog(grid, cfg, workdir, None, design=False)
    out = _icarus([paths["tb"].name, Path(netlist).resolve(), require("osu018-verilog")], learn_verilog.TB,
                  workdir, learn_verilog.plusargs(grid, cfg, load=True))
    got, cycles = learn_verilog.parse_output(out, grid, cfg, "gate-level learning run of the layout netlist")
    want, _ = learn_on("model", grid, cfg)
    diff = first_learn_difference(got, want)
    return _finish(description, cfg.episodes, cycles, sum(r.steps for r in got.records), diff, workdir, t0)
