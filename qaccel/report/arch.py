"""The flow report's section on the three inference tops: thesis, pipelined, two agents (docs/spec.md 4.2, 4.3)."""


def _fmt(x, digits):
    return "-" if x is None else f"{x:.{digits}f}"


def architectures_section(syn):
    """Markdown lines comparing the thesis top of :class:`qaccel.synth.SynthReport` ``syn`` with its
    ``pipelined_variant`` and ``two_agent_variant`` (each a :class:`~qaccel.synth.VariantSummary`
    with its backend runs), or nothing when the flow synthesised neither."""
    variants = [(name, v) for name, v in (("pipelined top", syn.pipelined_variant),
                                          ("two agents (pipelined x2)", syn.two_agent_variant)) if v is not None]
    if not variants:
        return []
    head = " | ".join(name for name, _ in variants)
    out = ["## Three tops: the thesis's, the pipelined one, and two agents interleaved", "",
           "The same accelerator, ports and records. `pipelined` (docs/spec.md section 4.2, `--arch pipelined`): "
           "both memories read synchronously at the next position, as block RAM is, the step over two stages; "
           "`cycles` = steps + 5. `two agents` (section 4.3, `--agents 2`): two independent agents (agent 1 "
           "seeded with seed ^ 0x9E3779B9) in a two-deep ring of registers over one datapath cut in two, each a "
           "step every second cycle, together one step per cycle; `cycles` = max(2 N0 + 9, 2 N1 + 10). All run "
           "one step per cycle, so steps/s = Fmax. FPGA: nextpnr with its clock goal as constraint (`--freq`).", "",
           f"| | thesis top | {head} |", "|---|---|" + "---|" * len(variants),
           f"| OSU018 cell area µm² | {syn.asic.total_um2:,.0f} | "
           + " | ".join(f"{v.total_um2:,.0f}" for _, v in variants) + " |",
           f"| OSU018 Fmax MHz (OpenSTA) | {_fmt(syn.timing.fmax_mhz, 1)} | "
           + " | ".join(_fmt(v.fmax_mhz, 1) for _, v in variants) + " |",
           f"| critical path | `{syn.timing.critical_path}` | "
           + " | ".join(f"`{v.critical_path}`" for _, v in variants) + " |"]
    thesis_fpga = {f.device: f for f in syn.fpga}
    for device in thesis_fpga:
        t = thesis_fpga[device]
        ps = [next((p for p in v.fpga if p["device"] == device), None) for _, v in variants]
        goal = next((p["target_mhz"] for p in ps if p), None)
        tmem = ", ".join(f"{m.memory.rsplit('.', 2)[-2]}: {m.mapped_to}" for m in t.memories)
        out += [f"| {device} LUTs / FFs / block RAMs | {t.luts_design} / {t.ffs_design} / {t.brams} | "
                + " | ".join(f"{p['luts']} / {p['ffs']} / {p['brams']}" if p else "-" for p in ps) + " |",
                f"| {device} Fmax MHz (goal {goal:g}) | {_fmt(t.fmax_mhz, 1)} | "
                + " | ".join(_fmt(p["fmax_mhz"], 1) if p else "-" for p in ps) + " |",
                f"| {device} memories | {tmem} | "
                + " | ".join(", ".join(f"{k}: {m}" for k, m in sorted(p["memories"].items())) if p else "-"
                             for p in ps) + " |"]
    out.append("")
    for name, v in variants:
        runs = ", ".join(f"{b}: {'equal' if r.equal_to_model else 'NOT equal'} ({r.episodes} episodes, "
                         f"{r.cycles} cycles for {r.steps} steps)" for b, r in v.backends.items())
        out.append(f"The {name} against the model on the slippery run: {runs}.")
    return out + [""]
