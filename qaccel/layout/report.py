"""``report.md`` and ``metrics.json`` of ``qaccel layout``, beside the thesis's chip (Figure 4.11,
Tables 3.6 and 4.3)."""

from qaccel import toolchain
from qaccel import thesis
from qaccel.report.flow import THESIS_BLOCKS
from .netlist import CLOCK_BLOCK, CLOCK_BUFFER, CLOCK_FANOUT


def metrics(res):
    """The :data:`qaccel.report.metrics.METRICS` figures of a :class:`~qaccel.layout.result.LayoutResult`."""
    m = {
        "design__die__area": res.die_area_um2,
        "design__core__area": res.core_area_um2,
        "design__instance__utilization": res.utilization,
        "design__instance__count": res.cells,
        "design__instance__area": res.cell_area_um2,
        "route__wirelength": res.wirelength_um,
        "route__vias": res.vias,
        "qaccel__route__via_repairs": len(res.via_repairs),
        "magic__drc_error__count": res.drc.errors,
        "design__lvs_error__count": res.lvs.errors,
        "qaccel__fmax__mhz": res.pre_route_fmax_mhz,
        "qaccel__route__fmax__mhz": res.post_route.fmax_mhz,
        "qaccel__route__parasitic_cap": res.parasitics_pf,
        "qaccel__layout__seconds": res.seconds.total,
    }
    if res.power:
        p = res.power[0]
        m.update({"power__internal__total": p.internal_mw, "power__switching__total": p.switching_mw,
                  "power__leakage__total": p.leakage_mw, "power__total": p.total_mw,
                  "qaccel__power__clock__mhz": p.clock_mhz, "qaccel__power__input_nets": p.input_nets_switching_mw,
                  "qaccel__power__clock_pins": p.clock_pins_mw,
                  "qaccel__energy_per_step__pj": p.energy_per_step_pj,
                  "qaccel__gate_run__equal_to_model": res.gate_run.equal_to_model})
        if len(res.power) > 1:
            m["qaccel__power__fmax__total"] = res.power[1].total_mw
    return m


def _f(v, digits=1):
    return "-" if v is None else f"{v:,.{digits}f}"


def _checks(res):
    d, v = res.drc, res.lvs
    rows = [f"- **DRC** (magic, SCN6M_SUBM.10 rules, {d.cells} of the cells): **{d.errors} errors**"
            + ("" if not d.violations else "; " + "; ".join(f"{x.rule}: {x.count}" for x in d.violations[:5])),
            f"- **LVS** (netgen, layout extraction vs the synthesised netlist): **{v.errors} errors**, "
            f"{v.layout_devices} devices in the layout and {v.schematic_devices} in the netlist; {v.match}"
            + ("" if not v.details else " First: " + v.first),
            "- qrouter's off-grid via opens (qaccel/layout/viarepair.py) repaired before the checks: "
            + (", ".join(f"{r['net']} ({r['via']} at {r['via_um'][0]:.2f}, {r['via_um'][1]:.2f} um, {r['how']})"
                         for r in res.via_repairs) or "none") + ".",
            f"- Antenna: {res.antenna}.",
            "- GDS: magic's `gds write` of the routed layout: wires, vias, power grid and the cells' LEF abstracts "
            "(Debian's qflow-tech-osu018 has no GDS of the OSU018 cells, so the transistors are not in it)."]
    return ["## Checks", ""] + rows + [""]


def _power(res):
    if not res.power:
        return ["## Power", "", "Not analysed (no gate-level run).", ""]
    g, t36 = res.gate_run, thesis.TABLE_3_6_MW
    out = ["## Power (OpenSTA, OSU018 Liberty power tables, routed parasitics)", "",
           f"Activity: {g.description}: {g.episodes} episodes, {g.steps:,} steps in {g.cycles:,} cycles "
           f"({g.steps_per_cycle:.4f} steps per cycle), gate-level on the laid-out netlist under Icarus; "
           f"records equal to the model: {'yes' if g.equal_to_model else 'NO: ' + str(g.difference)}. "
           f"The VCD window is the run itself ({g.vcd_cycles:,} clock cycles from start to done).", "",
           "| mW | " + " | ".join(f"at {p.clock_mhz:g} MHz" for p in res.power) + " | thesis Table 3.6 (62.5 MHz) |",
           "|---|" + "---|" * (len(res.power) + 1)]

    def row(label, key, ref):
        return f"| {label} | " + " | ".join(f"{getattr(p, key):.4f}" for p in res.power) + f" | {ref} |"

    out += [row("internal", "internal_mw", ""), row("switching", "switching_mw", ""),
            "| **core dynamic** (internal + switching) | " + " | ".join(
                f"**{p.internal_mw + p.switching_mw:.4f}**" for p in res.power) + f" | {t36['core_dynamic']} |",
            row("leakage (core static)", "leakage_mw", t36["core_static"]),
            row("**core total**", "total_mw", ""),
            row("input nets (I/O side: clock and run inputs switched from the pins)", "input_nets_switching_mw",
                f"I/O {t36['io']}"),
            "| total with the I/O | " + " | ".join(f"{p.total_mw + p.input_nets_switching_mw:.4f}" for p in res.power)
            + f" | {t36['total']} |",
            "| energy per step, pJ | " + " | ".join(_f(p.energy_per_step_pj, 2) for p in res.power) + " | |", "",
            "Of the core total, flip-flops: " + ", ".join(f"{p.sequential_mw:.3f} mW" for p in res.power) + "; "
            "of that, their clock pins alone (OpenSTA at activity 0, the routed clock's slews): "
            + ", ".join(f"{p.clock_pins_mw:.3f} mW" for p in res.power) + ". That part is paid every cycle "
            "whatever the data does: a floor of a design that keeps its memories in flip-flops and clocks them "
            "all (no clock gating), " + _floor_note(res.power, t36) + " "
            "The thesis's figures are for its hand-made chip with a 40-pin pad ring: they include the I/O pads' "
            "power (7.88 mW) and a static power from its own simulation; ours are the standard-cell core without "
            "pads (the input nets' row is the switching of the core's input wires, charged from outside, not a pad "
            "model). Leakage is the Liberty `cell_leakage_power` of the OSU018 cells (typical corner).", "",
            "Method: OpenSTA evaluates each instance at a uniform activity of 0 and 1 transition per cycle; the "
            "switching part is scaled by the instance's output-net transitions per cycle from the VCD (exact), the "
            "data-pin internal part by the mean transitions per cycle of its pins, and the clock pins keep "
            "OpenSTA's 2 transitions per cycle (qaccel/layout/power.py says why: the Debian OpenSTA cannot take "
            "per-net activities). Dynamic power scales with the clock at a fixed activity per cycle.", ""]
    return out


def _floor_note(power, t36):
    """How the clock-pin floor at 62.5 MHz compares with the thesis's core dynamic power."""
    at = next((p for p in power if abs(p.clock_mhz - 62.5) < 1e-6), None)
    if at is None:
        return ""
    ref = float(t36["core_dynamic"])
    if at.clock_pins_mw > ref:
        return (f"and at 62.5 MHz it is {at.clock_pins_mw / ref:.1f}x the thesis's whole core dynamic "
                f"{ref} mW: that figure is out of reach for this design as it is (every flip-flop clocked every "
                "cycle through the routed clock net; fewer clocked flip-flops -- memories as SRAM macros, gated "
                "clocks -- and a clock tree's sharper edges would be the ways down).")
    return f"below the thesis's core dynamic {ref} mW at 62.5 MHz."


def _blocks(res):
    out = ["## Area per block (placed), beside thesis Table 4.3", "",
           "| block | cells | cell area µm² | placed footprint µm² | region µm² | wire µm | wire share | "
           "thesis Table 4.3 (hand layout) |", "|---|---|---|---|---|---|---|---|"]
    for b, r in res.blocks.items():
        t = THESIS_BLOCKS.get(b)
        ref = f"{t[0]}: {t[1]:,.0f} µm²" if t else ""
        out.append(f"| {b} | {r['instances']} | {r['cell_area_um2']:,.0f} | {r['placed_um2']:,.0f} | "
                   f"{r['region_um2']:,.0f} | {r['wire_um']:,.0f} | {100 * r['wire_share']:.1f}% | {ref} |")
    return out + ["", "Region: the bounding box of the block's placed cells (the placer spreads a block among "
                  "others, so regions overlap). Wire: routed length of the nets the block's cells drive.", ""]


def _clock_text(res):
    """How the clock reached the flip-flops (qaccel/layout/netlist.py: a tree beyond 512 pins)."""
    tree = res.blocks.get(CLOCK_BLOCK)
    if not tree:
        return "the clock is routed as one net (no clock tree: at most 512 clock pins, docs/choices.md)."
    return (f"the clock reaches its pins through a tree of {tree['instances']} {CLOCK_BUFFER} buffers of at most "
            f"{CLOCK_FANOUT} loads (more than 512 clock pins, docs/choices.md), each routed as a net.")


def markdown(res, title):
    """``report.md`` of a :class:`~qaccel.layout.result.LayoutResult`."""
    p, s = res.post_route, res.seconds
    x1, y1, x2, y2 = res.die_um
    lines = [f"# {title}", "", "![routed layout](layout.png)", "",
             "The netlist `qaccel synth` reports (Yosys/ABC, OSU018 cells, with its fanout buffers), placed with "
             "GrayWolf and routed with qrouter by qflow's own stage scripts, checked with magic and netgen, timed "
             "and analysed for power with OpenSTA. The counterpart of the thesis's hand layout (Figure 4.11: "
             f"{thesis.CHIP_AREA_MM2} mm² with a 40-pin pad ring); no pad ring here.", "",
             "## Floorplan, placement, routing", "",
             f"- Die {x2 - x1:.1f} x {y2 - y1:.1f} µm = **{res.die_area_um2:,.0f} µm²** "
             f"({res.die_area_um2 / 1e6:.4f} mm²); core (the rows) **{res.core_area_um2:,.0f} µm²**, aspect ratio "
             f"{res.aspect_ratio} asked; placement density "
             f"{'GrayWolf packing (no padding)' if res.density is None else res.density}.",
             f"- Cells: {res.cells} (the DEF's non-fill instances: {res.def_instances}), cell area "
             f"{res.cell_area_um2:,.0f} µm², **utilisation {100 * res.utilization:.1f}%**; {res.fill_cells} fill cells.",
             f"- Routing: 6 metal layers, **{res.wirelength_um / 1e3:,.2f} mm** of wire ("
             + ", ".join(f"{k} {v / 1e3:.2f}" for k, v in res.wirelength_by_layer_um.items())
             + f" mm), {res.vias:,} vias; power on the row rails and metal6 stripes; " + _clock_text(res)
             + f" Wire capacitance (qrouter's RC extraction): {res.parasitics_pf:.3f} pF.", ""]
    lines += _checks(res)
    lines += ["## Timing (OpenSTA)", "",
              f"Pre-route (ideal clock, no wires): Fmax **{_f(res.pre_route_fmax_mhz)} MHz**. Post-route (SPEF of the "
              f"routed wires, clock propagated through its net): **{_f(p.fmax_mhz)} MHz**, worst path "
              f"`{p.startpoint_cell}` -> `{p.endpoint_cell}` ({p.startpoint} -> {p.endpoint}), "
              f"{_f(p.arrival_ns, 3)} ns arrival. Thesis clock: {thesis.CLOCK_MHZ} MHz.", ""]
    lines += _power(res) + _blocks(res)
    lines += ["## Run", "", f"Seconds: place {s.place}, route {s.route}, magic {s.magic}, LVS {s.lvs}, STA {s.sta}, "
              f"gate run {s.gate_run}, power {s.power}; total {s.total}. Tools: "
              + ", ".join(f"{k}: {v}" for k, v in res.tools.items()) + f". Files in `{res.outdir}`.", ""]
    return "\n".join(lines + toolchain.markdown())
