"""Power: OpenSTA's analysis with the OSU018 Liberty power tables and the routed parasitics,
weighted by the switching activity of a gate-level run.

OpenSTA evaluates every instance's power (``sta::instance_power``: internal power from the
Liberty ``internal_power`` tables at the pin's slew and load, switching power 0.5 C V^2 of its
output net with the SPEF's wire capacitance, leakage from ``cell_leakage_power``) twice, with a
uniform activity of 0 and of 1 transition per clock cycle on every pin (duty 0.5;
``set_power_global_activity``). OpenSTA's power is linear in the pin activities, and its clock
pins always see the clock's 2 transitions per cycle, so per instance:

- leakage and the clock pins' internal power are the figures at activity 0;
- switching = (switching at 1) x the transitions per cycle of the instance's output net in the VCD
  (exact: OpenSTA's switching power is linear in that one activity);
- the rest of the internal power = (internal at 1 - internal at 0) x the mean transitions per
  cycle of the instance's non-clock pins in the VCD (exact when its pins toggle at one rate,
  first-order otherwise).

Why not the VCD per pin: the Debian OpenSTA (2019) has no ``read_vcd``/``read_saif``, its
``set_power_activity -pins`` fails, and activities set on internal pins with the command
underneath are overwritten by its own propagation in the fanout of the input ports (checked:
only part of them survive). Dynamic power is linear in the clock frequency at a fixed activity per
cycle, so one OpenSTA run at the thesis's 62.5 MHz gives the figures at any clock.

Nets driven from outside the core (the input ports: the clock and the run's inputs) switch
their pin and wire capacitance from the pad side: their switching power is I/O power, reported
apart (``input_nets_switching_mw``: 0.5 C V^2 f x activity, C from OpenSTA), as the thesis's
Table 3.6 reports I/O apart from the core.
"""

import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from .timing import constraints, design_setup, run_sta

#: Supply voltage of the OSU018 Liberty file (nom_voltage), V.
VDD_VOLTS = 1.8


@dataclass
class PowerFigures:
    """The power at ``clock_mhz``, mW; energies in pJ."""

    clock_mhz: float
    internal_mw: float
    switching_mw: float
    leakage_mw: float
    total_mw: float
    sequential_mw: float
    combinational_mw: float
    clock_pins_mw: float      # the flip-flops' internal power with no data moving (activity 0): a floor
    input_nets_switching_mw: float
    energy_per_step_pj: float | None
    energy_per_cycle_pj: float


def gate_pins(blif, directions):
    """``[(instance, pin, net, direction)]`` of a BLIF, instances named as qflow names them
    (``TYPE_k``); ``directions``: ``{cell: {pin: direction}}``."""
    count, out = {}, []
    for line in Path(blif).read_text().splitlines():
        if line.startswith(".gate "):
            _, ctype, *pins = line.split()
            count[ctype] = count.get(ctype, 0) + 1
            inst = f"{ctype}_{count[ctype]}"
            for p in pins:
                pin, _, net = p.partition("=")
                out.append((inst, pin, net, directions.get(ctype, {}).get(pin, "input")))
    return out


def power_tcl(instances, port_loads):
    """Tcl printing ``QP g instance internal switching leakage`` (W) at global activity g = 0 and 1,
    and ``QC port_net capacitance`` (F) of each input-port net (``port_loads``: net -> a load pin)."""
    names = " ".join(instances)
    ports = " ".join(f"{{{n} {p}}}" for n, p in port_loads.items())
    return f"""\
set corner [sta::cmd_corner]
foreach e {{{ports}}} {{
  lassign $e net pin
  set n [get_nets -of_objects [get_pins $pin]]
  puts "QC $net [expr {{([$n capacitance rise $corner max] + [$n capacitance fall $corner max]) / 2.0}}]"
}}
foreach g {{0.0 1.0}} {{
  sta::set_power_global_activity $g 0.5
  foreach i {{{names}}} {{
    lassign [sta::instance_power [get_cells $i] $corner] int sw leak tot
    puts "QP $g $i $int $sw $leak"
  }}
}}
"""


def parse_power_lines(text):
    """``({instance: {g: (internal, switching, leakage)}}, {port net: capacitance})`` of the Tcl's output."""
    inst, caps = {}, {}
    for m in re.finditer(r"^QP (\S+) (\S+) (\S+) (\S+) (\S+)\s*$", text, re.M):
        inst.setdefault(m.group(2), {})[float(m.group(1))] = tuple(float(m.group(k)) for k in (3, 4, 5))
    for m in re.finditer(r"^QC (\S+) (\S+)\s*$", text, re.M):
        caps[m.group(1)] = float(m.group(2))
    return inst, caps


def weigh(inst_power, pins, act, clocks=("clk",)):
    """Per instance ``(internal, switching, leakage, internal at activity 0)`` W at the analysis
    clock, from OpenSTA's figures at activity 0 and 1 (:func:`parse_power_lines`) and the VCD
    activity ``act``. The last is the clock pins' share: what a flip-flop draws with no data moving."""
    by_inst = {}
    for inst, pin, net, direction in pins:
        by_inst.setdefault(inst, []).append((net, direction))
    out = {}
    for inst, nets in by_inst.items():
        p0, p1 = inst_power[inst][0.0], inst_power[inst][1.0]
        outs = [act.per_cycle(n) for n, d in nets if d == "output"]
        data = [act.per_cycle(n) for n, d in nets if n not in clocks]
        a_out = sum(outs) / len(outs) if outs else 0.0
        a_data = sum(data) / len(data) if data else 0.0
        out[inst] = (p0[0] + (p1[0] - p0[0]) * a_data, p1[1] * a_out, p0[2], p0[0])
    return out


def analyse(workdir, name, liberty, netlist, top, spef, pins, act, inputs, clock_mhz=62.5):
    """OpenSTA at ``clock_mhz``; return ``(per instance (internal, switching, leakage) W,
    input-port nets' switching W)``."""
    missing = sorted({net for _, _, net, _ in pins if net not in act.toggles})
    if missing:
        raise UserError(f"power: {len(missing)} nets of the netlist are not in the VCD (first: {missing[0]})")
    instances = sorted({i for i, _, _, _ in pins})
    port_loads = {}
    for inst, pin, net, direction in pins:
        if net in inputs and direction != "output":
            port_loads.setdefault(net, f"{inst}/{pin}")
    tcl = Path(workdir) / f"{name}_instances.tcl"
    tcl.write_text(power_tcl(instances, port_loads))
    script = (design_setup(liberty, netlist, top, spef) + constraints(1000.0 / clock_mhz)
              + f"source {{{tcl.name}}}\n")
    run = run_sta(script, workdir, name)
    inst_power, caps = parse_power_lines(run.output)
    lost = [i for i in instances if set(inst_power.get(i, {})) != {0.0, 1.0}]
    if lost:
        raise UserError(f"power: OpenSTA gave no power for {len(lost)} instances (first {lost[0]}); "
                        f"see {run.log_path}")
    per_inst = weigh(inst_power, pins, act)
    ports_w = sum(0.5 * VDD_VOLTS ** 2 * c * act.per_cycle(n) * clock_mhz * 1e6 for n, c in caps.items())
    return per_inst, ports_w


def figures(per_inst, ports_w, clock_mhz, at_mhz, steps_per_cycle, sequential):
    """:class:`PowerFigures` at ``at_mhz`` from :func:`analyse`'s result at ``clock_mhz`` (dynamic
    power scales with the clock; leakage does not). ``sequential``: the flip-flop instances."""
    k = at_mhz / clock_mhz
    internal = sum(v[0] for v in per_inst.values()) * k
    switching = sum(v[1] for v in per_inst.values()) * k
    leakage = sum(v[2] for v in per_inst.values())
    seq = sum(v[0] * k + v[1] * k + v[2] for i, v in per_inst.items() if i in sequential)
    clock_pins = sum(v[3] * k for i, v in per_inst.items() if i in sequential)
    total = internal + switching + leakage
    per_cycle = total / (at_mhz * 1e6)
    return PowerFigures(
        clock_mhz=round(at_mhz, 3), internal_mw=internal * 1e3, switching_mw=switching * 1e3,
        leakage_mw=leakage * 1e3, total_mw=total * 1e3, sequential_mw=seq * 1e3,
        combinational_mw=(total - seq) * 1e3, clock_pins_mw=clock_pins * 1e3, input_nets_switching_mw=ports_w * k * 1e3,
        energy_per_step_pj=per_cycle / steps_per_cycle * 1e12 if steps_per_cycle else None,
        energy_per_cycle_pj=per_cycle * 1e12)
