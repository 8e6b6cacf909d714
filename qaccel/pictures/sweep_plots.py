"""The Table 3.1 sweep as plots: area, Fmax and throughput against the number of states.

:func:`sweep_figure` draws the rows of :func:`qaccel.sweep.run_sweep`
(:class:`qaccel.sweep.SweepRow`, or their ``sweep.json`` dicts) in four
panels -- ASIC cell area, FPGA LUTs, Fmax (ASIC and FPGA) and steps or
updates per second -- with one line per action count (4, 8) and kind
(inference accelerator, on-chip learner). The thesis's chip and the
published accelerators the project compares itself with (the anchors, as
:data:`qaccel.learn_report.PUBLISHED` cites them) are marked where they give a
number for a number of states; one without a state count is a horizontal
line. Returns the :class:`SweepPlot` of every point drawn.
"""

from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path

from .. import thesis
from .canvas import LABEL, SMALL, TICK, TITLE, figure

#: Published points (see qaccel.learn_report.PUBLISHED): (label, states, samples per second).
ANCHOR_RATES = [("Spanò 2019: 8x4 Q-matrix, 222 M samples/s", 8, 222e6),
                ("Spanò 2019: 256x16 Q-matrix, 93 M samples/s", 256, 93e6)]
#: Published rates without a state count: (label, samples per second).
ANCHOR_LINES = [("QTAccel 2020: 180 M samples/s (no state count)", 180e6)]
#: Published clock ranges over a range of states: (label, (lowest, highest states), (lowest, highest MHz)).
ANCHOR_FMAX = [("FAQ 2022: 211-300 MHz, 16-262,144 states", (16, 262144), (211.0, 300.0))]

STYLE = {4: dict(marker="o", color="#1f77b4"), 8: dict(marker="s", color="#d62728")}


@dataclass
class SweepPlot:
    """What :func:`sweep_figure` drew: ``series[panel][label]`` the ``[(states, value), ...]`` of each
    line, ``anchors[panel]`` the marked reference points as ``(label, states, value)``."""

    path: str
    series: dict = field(default_factory=dict)
    anchors: dict = field(default_factory=dict)


def _get(x, *keys):
    for k in keys:
        if x is None:
            return None
        x = x.get(k) if isinstance(x, dict) else getattr(x, k, None)
    return x


def _dicts(rows):
    return [asdict(r) if is_dataclass(r) else dict(r) for r in rows]


def _line(ax, out, panel, label, points, dashed=False, hollow=(), **style):
    """Plot ``points`` [(states, value)] sorted, as one line; record it in ``out``."""
    points = sorted(p for p in points if p[1] is not None)
    if not points:
        return
    xs, ys = zip(*points)
    ax.plot(xs, ys, linestyle="--" if dashed else "-", label=label, linewidth=1.6, markersize=6, **style)
    for x, y in points:
        if x in hollow:
            ax.plot([x], [y], marker=style.get("marker"), markersize=9, markerfacecolor="white",
                    markeredgecolor=style.get("color"), linestyle="none")
    out.series.setdefault(panel, {})[label] = [list(p) for p in points]


def sweep_figure(rows, path, title="qaccel: thesis Table 3.1 configurations"):
    """Write the four panels of ``rows`` (SweepRow objects or dicts) to ``path``; return the :class:`SweepPlot`."""
    rows = _dicts(rows)
    out = SweepPlot(path=str(path))
    fig = figure(13, 10.5)
    (area, luts), (fmax, rate) = fig.subplots(2, 2)
    device = next((r["fpga"]["device"] for r in rows if r.get("fpga")), None)
    learners = any(r.get("learner") for r in rows)
    for n in (4, 8):
        mine = [r for r in rows if r["actions"] == n]
        if not mine:
            continue
        st = STYLE[n]
        _line(area, out, "area", f"inference, {n} actions", [(r["states"], r["area_mm2"]) for r in mine], **st)
        _line(fmax, out, "fmax", f"inference ASIC, {n} actions", [(r["states"], r["fmax_mhz"]) for r in mine], **st)
        _line(rate, out, "rate", f"inference, {n} actions (steps/s)",
              [(r["states"], r["steps_per_second"]) for r in mine], **st)
        if device:
            fp = [r for r in mine if r.get("fpga")]
            _line(luts, out, "luts", f"inference, {n} actions", [(r["states"], _get(r, "fpga", "luts")) for r in fp],
                  **st)
            _line(fmax, out, "fmax", f"inference {device}, {n} actions",
                  [(r["states"], _get(r, "fpga", "fmax_mhz")) for r in fp], dashed=True, **st)
        lr = [r for r in mine if r.get("learner")]
        if lr:
            macro = {r["states"] for r in lr if r["learner"]["q_memory"] == "macro"}
            lst = dict(st, color="#2ca02c" if n == 4 else "#9467bd")
            _line(area, out, "area", f"learner, {n} actions (with Q memory)",
                  [(r["states"], _learner_area(r["learner"]) / 1e6) for r in lr], dashed=True, hollow=macro, **lst)
            _line(fmax, out, "fmax", f"learner ASIC, {n} actions", [(r["states"], r["learner"]["fmax_mhz"]) for r in lr],
                  dashed=True, hollow=macro, **lst)
            _line(rate, out, "rate", f"learner, {n} actions (updates/s)",
                  [(r["states"], None if r["learner"]["fmax_mhz"] is None else r["learner"]["fmax_mhz"] * 1e6)
                   for r in lr], dashed=True, hollow=macro, **lst)
    states = [r["states"] for r in rows] or [16]
    _thesis_and_anchors(area, fmax, rate, out, (min(states + [16]), max(states + [16])))
    for ax, name, unit in ((area, "ASIC cell area (OSU018 180 nm)", "mm²"),
                           (luts, f"FPGA size ({device or 'no FPGA in this sweep'})", "LUTs"),
                           (fmax, "Fmax (ASIC: OpenSTA typical corner; FPGA: nextpnr)", "MHz"),
                           (rate, "throughput (qaccel: ASIC Fmax x 1 per cycle; published: FPGA training)", "per second")):
        ax.set_title(name, fontsize=LABEL)
        ax.set_ylabel(unit, fontsize=LABEL)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("states (grid cells)", fontsize=LABEL)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=TICK)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=SMALL, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    area.set_yscale("log")
    rate.set_yscale("log")
    if learners:
        title += ("\nhollow markers: the learner's Q memory is a macro there: its area the model's (beside the "
                  "cells), its read and write times not in the Fmax;\nlearner updates/s = Fmax x 1 update per "
                  "cycle (bubbles not counted)")
    if not device:
        luts.text(0.5, 0.5, "no FPGA target in this sweep", ha="center", va="center", transform=luts.transAxes,
                  fontsize=LABEL, color="#777777")
    fig.suptitle(title, fontsize=TITLE)
    fig.savefig(Path(path))
    return out


def _learner_area(x):
    """A learner's area with its Q memory: the cells (which hold the memory when it is flip-flops),
    plus the memory's modelled area when it is a macro (qaccel.sweep.SweepLearner)."""
    return x["area_um2"] + (x["q_memory_model_um2"] if x["q_memory"] == "macro" else 0)


def _thesis_and_anchors(area, fmax, rate, out, span):
    """The thesis's chip (16 states, 4 actions) and the published points, each recorded in ``out``;
    a published range of states is drawn where it overlaps ``span`` (the states plotted)."""
    marks = [(area, "area", f"thesis chip with pads ({thesis.CHIP_AREA_MM2:g} mm²)", 16,
              thesis.CHIP_AREA_MM2),
             (fmax, "fmax", f"thesis clock ({thesis.CLOCK_MHZ:g} MHz)", 16, thesis.CLOCK_MHZ)]
    for ax, panel, label, states, value in marks:
        ax.plot([states], [value], marker="*", markersize=15, color="#ff7f0e", markeredgecolor="#333333",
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
            fmax.fill_between([x0, x1], f0, f1, color="#8c564b", alpha=0.15, label=label)
            out.anchors.setdefault("fmax", []).append((label, (x0, x1), (f0, f1)))
