"""Post-route static timing: OpenSTA on the laid-out netlist with the routed wires' parasitics.

The constraints are the pre-route ones of :mod:`qaccel.synth.sta` (one clock on ``clk``, input
and output delays 0, inputs driven by a BUFX2, outputs unloaded) with two changes a routed
design brings: the SPEF of :mod:`qaccel.layout.spef` is read, so every net's delay and load
include its wire resistance and capacitance; and the clock is propagated (``set_propagated_clock``)
through its routed net, so the skew between flip-flops is in the slack. Up to 512 clock pins the
clock port drives all flip-flops through one routed net; beyond, through the buffer tree of
:mod:`qaccel.layout.netlist`, whose cells' delays are then in the clock paths (the port itself
is ideal, as before routing). Fmax is ``1000 / (period - worst slack)`` as before routing, so the two compare.
"""

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from ..synth.sta import parse_sta_report
from ..tools import run_tool


@dataclass
class PostRouteTiming:
    """OpenSTA's worst setup path after routing (``startpoint``/``endpoint`` are layout instance
    pins; ``startpoint_cell`` / ``endpoint_cell`` their Yosys names), Fmax, WNS/TNS."""

    tool: str
    netlist: str
    parasitics: str | None
    clock: str
    clock_ns: float
    startpoint: str | None
    endpoint: str | None
    startpoint_cell: str | None
    endpoint_cell: str | None
    arrival_ns: float | None
    slack_ns: float | None
    min_period_ns: float | None
    fmax_mhz: float | None
    logic_levels: int | None
    seconds: float
    warnings: list = field(default_factory=list)


def constraints(clock_ns, clock_port="clk", driving_cell="BUFX2", propagated=True):
    """The SDC part of the scripts (timing and power share it)."""
    prop = "set_propagated_clock [all_clocks]\n" if propagated else ""
    return f"""\
create_clock -name clk -period {clock_ns} [get_ports {{{clock_port}}}]
{prop}set inputs [delete_from_list [all_inputs] [get_ports {{{clock_port}}}]]
set_input_delay 0 -clock clk $inputs
set_driving_cell -lib_cell {driving_cell} $inputs
set_output_delay 0 -clock clk [all_outputs]
"""


def design_setup(liberty, netlist, top, spef):
    return (f"read_liberty {{{liberty}}}\nread_verilog {{{netlist}}}\nlink_design {{{top}}}\n"
            + (f"read_spef {{{spef}}}\n" if spef else ""))


def run_sta(script, workdir, name, timeout=3600):
    """Run an OpenSTA script (``workdir/name.tcl``); return the run. OpenSTA prints ``Error`` and
    exits 0, so an error line raises here."""
    path = Path(workdir) / f"{name}.tcl"
    path.write_text(script)
    run = run_tool(["sta", "-no_init", "-no_splash", "-exit", path.name], workdir,
                   log_path=Path(workdir) / f"{name}.log", timeout=timeout)
    errors = [ln.strip() for ln in run.output.splitlines() if ln.lstrip().startswith("Error")]
    if errors:
        raise UserError(f"sta reported an error ({errors[0]}); see the log {run.log_path}")
    return run


def post_route_timing(workdir, liberty, netlist, top, spef, instances, clock_ns=10.0):
    """OpenSTA timing of ``netlist`` with ``spef`` (None: no parasitics) in ``workdir``.
    ``instances``: ``{instance: (Yosys name, type, block)}`` to name the path's ends."""
    script = (design_setup(liberty, netlist, top, spef) + constraints(clock_ns)
              + 'puts "QACCEL-BEGIN-MAX"\n'
              + "report_checks -path_delay max -format full_clock_expanded -fields {nets} -digits 3\n"
              + 'puts "QACCEL-END-MAX"\n')
    run = run_sta(script, workdir, "sta_post_route")
    text = run.output
    path = parse_sta_report(text.split("QACCEL-BEGIN-MAX", 1)[-1].split("QACCEL-END-MAX", 1)[0])
    warnings = sorted({ln.strip() for ln in text.splitlines() if ln.startswith("Warning")})[:20]

    def cell(pin):
        inst = (pin or "").split("/")[0]
        return instances[inst][0] if inst in instances else pin

    common = dict(tool="OpenSTA", netlist=str(netlist), parasitics=None if spef is None else str(spef),
                  clock=f"propagated through its routed net from port clk, {clock_ns} ns", clock_ns=clock_ns,
                  seconds=round(run.seconds, 3), warnings=warnings)
    if path is None or path.slack_ns is None:
        return PostRouteTiming(**common, startpoint=None, endpoint=None, startpoint_cell=None, endpoint_cell=None,
                               arrival_ns=None, slack_ns=None, min_period_ns=None, fmax_mhz=None, logic_levels=None)
    period = clock_ns - path.slack_ns
    return PostRouteTiming(**common, startpoint=path.startpoint, endpoint=path.endpoint,
                           startpoint_cell=cell(path.startpoint), endpoint_cell=cell(path.endpoint),
                           arrival_ns=path.arrival_ns, slack_ns=path.slack_ns, min_period_ns=round(period, 3),
                           fmax_mhz=round(1000.0 / period, 3) if period > 0 else None,
                           logic_levels=path.logic_levels)
