"""The layout stages in order (:func:`layout_design`); see :mod:`qaccel.layout`."""

import time
from dataclasses import asdict
from pathlib import Path

from ..errors import UserError
from ..synth import read_liberty
from ..tools import require, run_tool, say, tool_version
from . import deffile, lvs, magic, netlist, pins, power, spef, timing, viarepair
from .qflow import DEFAULT_DENSITY, QflowProject, tech_file
from .result import LayoutResult, Seconds, block_table, core_box

#: The thesis's clock (Table 3.5), MHz: power is reported there and at the post-route Fmax.
THESIS_MHZ = 62.5

#: Debian tools the layout needs (checked before any work).
TOOLS = ("qflow", "graywolf", "qrouter", "magic", "netgen-lvs", "blif2BSpice", "blif2Verilog", "sta", "iverilog",
         "osu018-liberty", "osu018-verilog")


def check_tools():
    """Every tool of :data:`TOOLS`, or a :class:`UserError` naming the package of the first missing one."""
    for tool in TOOLS:
        require(tool)


def versions():
    """One version line per tool of the layout."""
    out = {"sta": tool_version("sta"), "magic": tool_version("magic"), "netgen-lvs": None, "qrouter": None}
    for tool, argv in (("qrouter", ["qrouter", "-h"]), ("netgen-lvs", ["netgen-lvs", "-batch", "quit"])):
        try:
            text = run_tool(argv, ".", log_path="/dev/null", timeout=60).output
        except UserError:
            continue
        out[tool] = next((ln.strip() for ln in text.splitlines() if "ersion" in ln or ln.startswith("Netgen")), None)
    return out


def port_names(blif):
    """The ``.inputs`` and ``.outputs`` names of a BLIF written by :mod:`.netlist`."""
    ins = outs = []
    for line in Path(blif).read_text().splitlines():
        if line.startswith(".inputs "):
            ins = line.split()[1:]
        elif line.startswith(".outputs "):
            outs = line.split()[1:]
    return ins, outs


def _netlists(synth, out, top, lib_cells):
    """The BLIF of the buffered flat netlist and its Verilog (blif2Verilog) in ``out``; returns
    (blif path, :mod:`.netlist` result, Verilog path, the gate pins of the power analysis)."""
    blif = out / f"{top}.blif"
    nl = netlist.write_blif(Path(synth.outdir) / "asic_flat_buffered.json", top, synth.design.blocks, blif,
                            lib_cells)
    verilog = out / f"{top}.v"
    verilog.write_text(run_tool(["blif2Verilog", "-c", "-p", "-v", "vdd", "-g", "gnd", blif], out,
                                log_path=out / "blif2Verilog.log").output)
    gate_pins = power.gate_pins(blif, {c: v.pins for c, v in lib_cells.items()})
    return blif, nl, verilog, gate_pins


def _place(project, nl, timeout, sec):
    """Placement (qflow: GrayWolf), with the pins of its DEFs lengthened (:mod:`.pins`)."""
    say(f"placement (qflow: GrayWolf, {nl.cells} cells) ...", "layout")
    t0 = time.monotonic()
    project.stage("place", timeout)
    for f in (project.file(".def"), project.file("_unroute.def")):
        text, _ = pins.lengthen_pins(f.read_text())
        f.write_text(text)
    sec.place = round(time.monotonic() - t0, 3)


def _route(project, top, timeout, sec):
    """Routing (qrouter), with its off-grid via opens repaired (:mod:`.viarepair`); returns
    (the routed DEF, the repairs)."""
    say(f"placement done in {sec.place:.1f} s; routing (qrouter) ...", "layout")
    t0 = time.monotonic()
    project.stage("route", timeout)
    sec.route = round(time.monotonic() - t0, 3)
    routed = project.file(".def")
    original = routed.read_text()
    text, repairs = viarepair.repair_offset_vias(original)
    if repairs:                      # qrouter's own DEF kept beside it (the SPEF is from its .rc)
        routed.with_name(f"{top}_unrepaired.def").write_text(original)
        routed.write_text(text)
        say("repaired qrouter's off-grid via open on " + ", ".join(r.net for r in repairs), "layout")
    say(f"routing done in {sec.route:.1f} s; magic: layout, extraction, GDS, DRC ...", "layout")
    return routed, repairs


def _drc_lvs(project, top, blif, out, timeout, sec):
    """magic (layout, extraction, GDS, DRC), then LVS (netgen) in ``out/lvs``; returns (drc, lvs)."""
    t0 = time.monotonic()
    drc, _ = magic.run_magic(project.layout, top, timeout)
    sec.magic = round(time.monotonic() - t0, 3)
    t0 = time.monotonic()
    lvs_dir = out / "lvs"
    lvs_dir.mkdir(exist_ok=True)
    schematic = lvs.schematic_netlist(blif, lvs_dir / f"{top}.spc")
    lvs_res = lvs.run_lvs(project.file(".spice"), schematic, top, lvs_dir, timeout)
    sec.lvs = round(time.monotonic() - t0, 3)
    say(f"DRC: {drc.errors} errors; LVS: {lvs_res.errors} errors ({lvs_res.match})", "layout")
    return drc, lvs_res


def _post_route_sta(project, out, top, liberty, verilog, nl, ins, outs, pre_route_mhz, sec):
    """The SPEF of qrouter's parasitics, then OpenSTA on it; returns (the RC nets, the post-route timing)."""
    t0 = time.monotonic()
    rc_nets = spef.write_spef(project.file(".rc"), out / f"{top}.spef", top, ins, outs)
    post = timing.post_route_timing(out, liberty, verilog, top, out / f"{top}.spef", nl.instances)
    sec.sta = round(time.monotonic() - t0, 3)
    say(f"post-route Fmax {post.fmax_mhz} MHz (pre-route {pre_route_mhz} MHz)", "layout")
    return rc_nets, post


def _result(synth, out, project, routed, nl, lib_cells, macros, gate_pins, density, drc, lvs_res, repairs, post,
            rc_nets, verilog, blif):
    """The :class:`LayoutResult` of the routed DEF, its checks and post-route timing (no power yet)."""
    d = deffile.read_def(routed)
    core = core_box(d.components, macros)
    core_area = (core[2] - core[0]) * (core[3] - core[1])
    cell_area = sum(lib_cells[t].area for _, t, _ in nl.instances.values())
    fills = [c for c in d.components if c.name not in nl.instances]
    top = synth.design.name
    return LayoutResult(
        top=top, outdir=str(out), cells=nl.cells, def_instances=len(d.components) - len(fills), fill_cells=len(fills),
        die_um=d.die, core_um=tuple(round(v, 3) for v in core), die_area_um2=round(d.die_area_um2, 1),
        core_area_um2=round(core_area, 1), cell_area_um2=round(cell_area, 1),
        utilization=round(cell_area / core_area, 4), wirelength_um=round(d.wirelength_um(), 1),
        wirelength_by_layer_um={layer: round(d.wirelength_um(layer), 1) for layer in sorted({w.layer for w in d.wires})},
        vias=len(d.vias), density=density, aspect_ratio=project.aspect, drc=drc, lvs=lvs_res,
        via_repairs=[asdict(r) for r in repairs],
        antenna="not checked: the OSU018 LEF and magic tech file define no antenna rules",
        pre_route_fmax_mhz=synth.timing.fmax_mhz, post_route=post,
        parasitics_pf=round(sum(n.cap_pf for n in rc_nets), 4),
        blocks=block_table(d, nl.instances, gate_pins, macros, lib_cells),
        files={"def": str(routed), "mag": str(project.file(".mag")), "gds": str(project.file(".gds")),
               "spice": str(project.file(".spice")), "spef": str(out / f"{top}.spef"), "netlist": str(verilog),
               "blif": str(blif)})


def _power(res, gate_run, out, top, liberty, verilog, gate_pins, ins, nl, lib_cells, sec):
    """The gate-level run of the laid-out netlist, then its power at :data:`THESIS_MHZ` and the
    post-route Fmax, into ``res``."""
    say("gate-level run of the laid-out netlist (Icarus, VCD) ...", "layout")
    run = gate_run(verilog, out / "gate")
    sec.gate_run = run.seconds
    res.gate_run = run
    t0 = time.monotonic()
    per_inst, ports_w = power.analyse(out, "power", liberty, verilog, top, out / f"{top}.spef", gate_pins,
                                      run.activity, set(ins), THESIS_MHZ)
    seq = {i for i, (_, t, _) in nl.instances.items() if lib_cells[t].sequential}
    clocks = [THESIS_MHZ] + ([res.post_route.fmax_mhz] if res.post_route.fmax_mhz else [])
    res.power = [power.figures(per_inst, ports_w, THESIS_MHZ, f, run.steps_per_cycle, seq) for f in clocks]
    sec.power = round(time.monotonic() - t0, 3)


def layout_design(synth, outdir, gate_run=None, density=DEFAULT_DENSITY, timeout=3600):
    """Place, route and check the netlist of ``synth`` (a :class:`~qaccel.synth.SynthReport`) in
    ``outdir``; return the :class:`~qaccel.layout.result.LayoutResult`.

    gate_run
        None (no power), or a function ``(netlist.v, workdir) -> GateRun`` that runs the laid-out
        netlist (:mod:`.gaterun`); its VCD gives the power analysis its activity.
    density
        qflow's placement density (default :data:`~.qflow.DEFAULT_DENSITY`, 0.7; None: GrayWolf's
        own packing; see :mod:`.qflow`).

    DRC errors and LVS mismatches are recorded, not raised: the caller decides (``qaccel layout``
    exits 1 unless ``--allow-drc``).
    """
    t_start = time.monotonic()
    check_tools()
    if synth.asic is None:
        raise UserError("layout: the synthesis has no standard-cell netlist (asic=False)")
    out = Path(outdir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    top, sec = synth.design.name, Seconds()
    liberty = require("osu018-liberty")
    lib_cells = read_liberty(liberty)
    macros = deffile.lef_macros(tech_file("osu018_stdcells.lef"))
    blif, nl, verilog, gate_pins = _netlists(synth, out, top, lib_cells)
    project = QflowProject(out / "qflow", top, density=density)
    project.set_up(blif, verilog)
    _place(project, nl, timeout, sec)
    routed, repairs = _route(project, top, timeout, sec)
    drc, lvs_res = _drc_lvs(project, top, blif, out, timeout, sec)
    ins, outs = port_names(blif)
    rc_nets, post = _post_route_sta(project, out, top, liberty, verilog, nl, ins, outs, synth.timing.fmax_mhz, sec)
    res = _result(synth, out, project, routed, nl, lib_cells, macros, gate_pins, density, drc, lvs_res, repairs,
                  post, rc_nets, verilog, blif)
    if gate_run is not None:
        _power(res, gate_run, out, top, liberty, verilog, gate_pins, ins, nl, lib_cells, sec)
    res.tools = versions()
    sec.total = round(time.monotonic() - t_start, 3)
    res.seconds = sec
    return res
