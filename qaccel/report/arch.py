"""The flow report's section on the three inference tops: thesis, pipelined, two agents (docs/spec.md 4.2, 4.3),
and the static variant of the thesis top (no PRNG, epsilon-greedy or slip)."""

from dataclasses import dataclass

from qaccel.synth import VariantSummary


def _fmt(x, digits):
    return "-" if x is None else f"{x:.{digits}f}"


def _na(x, digits):
    return "n/a" if x is None else f"{x:,.{digits}f}"


@dataclass
class Architectures:
    """The variants the flow synthesised beside its thesis top (``report.json`` ``architectures``), each a
    :class:`~qaccel.synth.VariantSummary` or None when not made: ``static`` (``QAccelerator(dynamic=False)``),
    ``pipelined`` (docs/spec.md section 4.2) and ``two_agent`` (section 4.3), these two with their backend runs."""

    static: VariantSummary | None = None
    pipelined: VariantSummary | None = None
    two_agent: VariantSummary | None = None

    def differences(self):
        """``(where, difference)`` of every backend run of the pipelined and two-agent tops that differed."""
        out = []
        for name, pv in (("pipelined", self.pipelined), ("two-agent", self.two_agent)):
            if pv is not None:
                out += [(f"{name} top, {b} backend, slippery run", r.difference) for b, r in pv.backends.items()
                        if not r.equal_to_model]
        return out


def static_metrics(st):
    """``qaccel__static__*`` of the static variant ``st`` (a VariantSummary)."""
    return {"qaccel__static__instance__area": st.total_um2, "qaccel__static__fmax__mhz": st.fmax_mhz}


def variant_metrics(name, pv):
    """``qaccel__NAME__*`` (``name`` ``pipelined`` or ``two_agent``) of the VariantSummary ``pv``: area, Fmax,
    equal to the model on every backend, and per FPGA device its Fmax and block RAMs."""
    m = {f"qaccel__{name}__instance__area": pv.total_um2, f"qaccel__{name}__fmax__mhz": pv.fmax_mhz,
         f"qaccel__{name}__equal_to_model": all(r.equal_to_model for r in pv.backends.values())}
    for p in pv.fpga:
        d = p["device"].replace("-", "_")
        m[f"qaccel__{name}__{d}__fmax__mhz"] = p["fmax_mhz"]
        m[f"qaccel__{name}__{d}__bram__count"] = p["brams"]
    return m


def static_lines(syn, st):
    """Markdown lines: the cost of the dynamic blocks, the thesis top ``syn`` (a SynthReport) beside its
    static variant ``st`` (None: nothing)."""
    if st is None:
        return []
    asic = syn.asic
    extra = asic.total_um2 - st.total_um2
    return ["Cost of the dynamic policy block and stochastic environment (thesis future work: PRNG, "
            "epsilon-greedy, slip): the same design without them (`QAccelerator(dynamic=False)`, the "
            f"thesis's static greedy architecture) is {st.total_um2:,.0f} µm² with Fmax "
            f"{_na(st.fmax_mhz, 1)} MHz (critical path `{st.critical_path}`); "
            f"with them {asic.total_um2:,.0f} µm² (+{extra:,.0f} µm², +{100 * extra / st.total_um2:.0f}%) "
            f"and {_na(syn.timing.fmax_mhz, 1)} MHz.", ""]


def static_summary(syn, st):
    """The line ``qaccel flow`` prints on the static variant ``st`` (None: none)."""
    if st is None:
        return []
    return [f"  dynamic blocks (PRNG, epsilon, slip) cost {syn.asic.total_um2 - st.total_um2:,.0f} um2; "
            f"Fmax without them {_na(st.fmax_mhz, 1)} MHz"]


def variants_summary(arch):
    """The lines ``qaccel flow`` prints on the pipelined and two-agent tops of ``arch`` (an
    :class:`Architectures` or None)."""
    lines = []
    for name, pv in (("pipelined top (--arch pipelined)", arch and arch.pipelined),
                     ("two agents (--arch pipelined --agents 2)", arch and arch.two_agent)):
        if pv is None:
            continue
        fp = "; ".join(f"{p['device']} {_na(p['fmax_mhz'], 1)} MHz, {p['brams']} block RAMs" for p in pv.fpga)
        ok = all(r.equal_to_model for r in pv.backends.values())
        lines.append(f"  {name}: Fmax {_na(pv.fmax_mhz, 1)} MHz"
                     + (f"; {fp}" if fp else "") + f"; {'equal to' if ok else 'DIFFERS from'} the model on "
                     f"{', '.join(pv.backends)}")
    return lines


def architectures_section(syn, arch):
    """Markdown lines comparing the thesis top of :class:`qaccel.synth.SynthReport` ``syn`` with the
    ``pipelined`` and ``two_agent`` tops of ``arch`` (an :class:`Architectures` or None; each a
    :class:`~qaccel.synth.VariantSummary` with its backend runs), or nothing when the flow synthesised neither."""
    variants = [(name, v) for name, v in (("pipelined top", arch and arch.pipelined),
                                          ("two agents (pipelined x2)", arch and arch.two_agent)) if v is not None]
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
