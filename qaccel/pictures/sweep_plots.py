"""The Table 3.1 sweep as plots: area, Fmax and throughput against the number of states.

:func:`sweep_figure` draws the rows of :func:`qaccel.flow.sweep.run_sweep`
(:class:`qaccel.flow.sweep.SweepRow`, or their ``sweep.json`` dicts) in five
panels -- ASIC cell area, FPGA LUTs, ASIC Fmax, FPGA Fmax, and steps or
updates per second -- with one line per top (``thesis``, ``pipelined``,
``pipelined x2``: docs/spec.md sections 4.2 and 4.3; every top takes one step
per cycle), action count (4, 8) and, on an FPGA, device; the
on-chip learner where the rows have one. The thesis's chip and the published
accelerators the project compares itself with (the anchors, as
:data:`qaccel.report.learn.PUBLISHED` cites them) are marked where they give a
number for a number of states; one without a state count is a horizontal
line. Returns the :class:`SweepPlot` of every point drawn.
"""

from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path

from qaccel import thesis
from .canvas import LABEL, SMALL, TICK, TITLE, figure

#: Published points (see qaccel.report.learn.PUBLISHED): (label, states, samples per second).
ANCHOR_RATES = [("Spanò 2019: 8x4 Q-matrix, 222 M samples/s", 8, 222e6),
                ("Spanò 2019: 256x16 Q-matrix, 93 M samples/s", 256, 93e6)]
#: Published rates without a state count: (label, samples per second).
ANCHOR_LINES = [("QTAccel 2020: 180 M samples/s (no state count)", 180e6)]
#: Published clock ranges over a range of states: (label, (lowest, highest states), (lowest, highest MHz)).
ANCHOR_FMAX = [("FAQ 2022: 211-300 MHz, 16-262,144 states", (16, 262144), (211.0, 300.0))]

#: Colour per (top, actions), in the order tops appear; marker per action count; line style per target
#: (ASIC solid, then one per FPGA device).
PALETTE = (("#1f77b4", "#d62728"), ("#17becf", "#e377c2"), ("#8c6d31", "#bcbd22"), ("#393b79", "#ad494a"))
MARKERS = {4: "o", 8: "s"}
LEARNER = {4: "#2ca02c", 8: "#9467bd"}
DEVICE_STYLES = (":", "--", (0, (5, 1, 1, 1)))


@dataclass
class SweepPlot:
    """What :func:`sweep_figure` drew: ``series[panel][label]`` the ``[(states, value), ...]`` of each
    line (panels ``area``, ``luts``, ``fmax``, ``fpga_fmax``, ``rate``), ``anchors[panel]`` the marked
    reference points as ``(label, states, value)``, ``hollow[panel][label]`` the states drawn hollow
    (a learner's macro Q memory; a design that does not fit its FPGA)."""

    path: str
    series: dict = field(default_factory=dict)
    anchors: dict = field(default_factory=dict)
    hollow: dict = field(default_factory=dict)


def _dicts(rows):
    return [asdict(r) if is_dataclass(r) else dict(r) for r in rows]


def _top(r):
    """A row's top: ``thesis``, ``pipelined``, ``pipelined x2`` (two agents, docs/spec.md section 4.3)."""
    agents = r.get("agents", 1)
    return r.get("arch", "thesis") + ("" if agents == 1 else f" x{agents}")


def _devices(r):
    """A row's FPGA builds: ``devices``, or the single ``fpga`` of an older sweep.json."""
    return r.get("devices") or ([r["fpga"]] if r.get("fpga") else [])


def _line(ax, out, panel, label, points, hollow=(), **style):
    """Plot ``points`` [(states, value)] sorted, as one line; those whose states are in ``hollow``
    get a hollow marker; record it all in ``out``."""
    points = sorted(p for p in points if p[1] is not None)
    if not points:
        return
    xs, ys = zip(*points)
    ax.plot(xs, ys, label=label, linewidth=1.6, markersize=6, **style)
    marks = [p for p in points if p[0] in hollow]
    for x, y in marks:
        ax.plot([x], [y], marker=style.get("marker"), markersize=9, markerfacecolor="white",
                markeredgecolor=style.get("color"), linestyle="none")
    out.series.setdefault(panel, {})[label] = [list(p) for p in points]
    if marks:
        out.hollow.setdefault(panel, {})[label] = [x for x, _ in marks]


def _per_second(mhz):
    return None if mhz is None else mhz * 1e6


def sweep_figure(rows, path, title="qaccel: thesis Table 3.1 configurations"):
    """Write the panels of ``rows`` (SweepRow objects or dicts) to ``path``; return the :class:`SweepPlot`."""
    rows = _dicts(rows)
    out = SweepPlot(path=str(path))
    fig = figure(13, 13.5)
    grid = fig.add_gridspec(3, 2)
    area, luts = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    fmax, ffmax = fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])
    rate = fig.add_subplot(grid[2, :])
    devices = list(dict.fromkeys(d["device"] for r in rows for d in _devices(r)))
    dstyle = dict(zip(devices, DEVICE_STYLES))
    tops = list(dict.fromkeys(_top(r) for r in rows))
    unfit = False
    for i, top in enumerate(tops):
        for n in (4, 8):
            mine = [r for r in rows if r["actions"] == n and _top(r) == top]
            if not mine:
                continue
            st = dict(color=PALETTE[i % len(PALETTE)][n == 8], marker=MARKERS[n])
            label = f"{top} top, {n} actions"
            _line(area, out, "area", label, [(r["states"], r["area_mm2"]) for r in mine], **st)
            _line(fmax, out, "fmax", label, [(r["states"], r["fmax_mhz"]) for r in mine], **st)
            _line(rate, out, "rate", f"{label} (steps/s)", [(r["states"], r["steps_per_second"]) for r in mine], **st)
            for dev in devices:
                builds = [(r["states"], d) for r in mine for d in _devices(r) if d["device"] == dev]
                hollow = {s for s, d in builds if not d.get("fits", True)}
                unfit = unfit or bool(hollow)
                fst = dict(st, linestyle=dstyle[dev])
                _line(luts, out, "luts", f"{dev}, {label}", [(s, d["luts"]) for s, d in builds], hollow, **fst)
                _line(ffmax, out, "fpga_fmax", f"{dev}, {label}", [(s, d["fmax_mhz"]) for s, d in builds], **fst)
                _line(rate, out, "rate", f"{dev}, {label} (steps/s)",
                      [(s, _per_second(d["fmax_mhz"])) for s, d in builds], **fst)
    learners = [r for r in rows if r.get("learner")]
    for n in (4, 8):
        lr = [r for r in learners if r["actions"] == n]
        if not lr:
            continue
        macro = {r["states"] for r in lr if r["learner"]["q_memory"] == "macro"}
        lst = dict(color=LEARNER[n], marker=MARKERS[n], linestyle="-.")
        _line(area, out, "area", f"learner, {n} actions (with Q memory)",
              [(r["states"], _learner_area(r["learner"]) / 1e6) for r in lr], macro, **lst)
        _line(fmax, out, "fmax", f"learner, {n} actions", [(r["states"], r["learner"]["fmax_mhz"]) for r in lr],
              macro, **lst)
        _line(rate, out, "rate", f"learner, {n} actions (updates/s)",
              [(r["states"], _per_second(r["learner"]["fmax_mhz"])) for r in lr], macro, **lst)
    states = [r["states"] for r in rows] + [16]
    _thesis_and_anchors(area, fmax, ffmax, rate, out, (min(states), max(states)))
    panels = ((area, "ASIC cell area (OSU018 180 nm)", "mm²", 2),
              (luts, f"FPGA size ({', '.join(devices) or 'no FPGA in this sweep'})", "LUTs", 2),
              (fmax, "ASIC Fmax (OpenSTA, typical corner)", "MHz", 2),
              (ffmax, "FPGA Fmax (nextpnr)", "MHz", 2),
              (rate, "throughput: qaccel at Fmax x 1 step or update per cycle; published FPGA training rates",
               "per second", 4))
    for ax, name, unit, ncol in panels:
        ax.set_title(name, fontsize=LABEL)
        ax.set_ylabel(unit, fontsize=LABEL)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("states (grid cells)", fontsize=LABEL)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=TICK)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=SMALL, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=ncol, frameon=False)
        else:
            ax.text(0.5, 0.5, "nothing to draw in this sweep", ha="center", va="center", transform=ax.transAxes,
                    fontsize=LABEL, color="#777777")
    area.set_yscale("log")
    rate.set_yscale("log")
    notes = []
    if learners:
        notes.append("learner: hollow where its Q memory is a macro (the model's area beside the cells; its read "
                     "and write times not in the Fmax); updates/s = Fmax x 1 (bubbles not counted)")
    if unfit:
        notes.append("FPGA: hollow where the design does not fit the device (Yosys's count before place and route)")
    fig.suptitle("\n".join([title] + notes), fontsize=TITLE)
    fig.savefig(Path(path))
    return out


def _learner_area(x):
    """A learner's area with its Q memory: the cells (which hold the memory when it is flip-flops),
    plus the memory's modelled area when it is a macro (qaccel.flow.sweep.SweepLearner)."""
    return x["area_um2"] + (x["q_memory_model_um2"] if x["q_memory"] == "macro" else 0)


def _thesis_and_anchors(area, fmax, ffmax, rate, out, span):
    """The thesis's chip (16 states, 4 actions) and the published points, each recorded in ``out``;
    a published range of states is drawn where it overlaps ``span`` (the states plotted)."""
    marks = [(area, "area", f"thesis chip with pads ({thesis.CHIP_AREA_MM2:g} mm²)", 16, thesis.CHIP_AREA_MM2),
             (fmax, "fmax", f"thesis clock ({thesis.CLOCK_MHZ:g} MHz)", 16, thesis.CLOCK_MHZ)]
    for ax, panel, label, states, value in marks:
        ax.plot([states], [value], marker="*", markersize=15, color="#ffd700", markeredgecolor="#333333",
                linestyle="none", label=label)
        out.anchors.setdefault(panel, []).append((label, states, value))
    for (label, states, value), marker in zip(ANCHOR_RATES, ("P", "X")):
        rate.plot([states], [value], marker=marker, markersize=10, color="#8c564b", linestyle="none", label=label)
        out.anchors.setdefault("rate", []).append((label, states, value))
    for label, value in ANCHOR_LINES:
        rate.axhline(value, color="#8c564b", linestyle=":", linewidth=1.4, label=label)
        out.anchors.setdefault("rate", []).append((label, None, value))
    for label, (s0, s1), (f0, f1) in ANCHOR_FMAX:
        x0, x1 = max(s0, span[0]), min(s1, span[1])
        if x0 < x1:
            ffmax.fill_between([x0, x1], f0, f1, color="#8c564b", alpha=0.15, label=label)
            out.anchors.setdefault("fpga_fmax", []).append((label, (x0, x1), (f0, f1)))
