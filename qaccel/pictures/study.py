"""The plot of a study (docs/spec.md section 12): episodes to convergence against the swept value.

:func:`study_figure` draws a study's JSON (:mod:`qaccel.runs.study`): x the swept value (the mean
number of walls for ``obstacles``; the two starting tables for ``transfer``), y the mean episodes to
policy and to value convergence over the seeds that converged, error bars from the least to the most,
and beside each point how many seeds converged. A point where no seed converged is left out.
Returns ``{"policy": [(x, mean), ...], "value": [...]}``, what was drawn.
"""

from .canvas import LABEL, SMALL, TICK, TITLE, figure
from .study_text import XLABELS

#: Measure -> (colour, marker, legend label, offset on x as a fraction of the x range).
SERIES = {"policy": ("#1f77b4", "o", "policy (optimal starts)", -0.01),
          "value": ("#d62728", "s", "values (|Q change|)", 0.01)}


def _title(study):
    what = {"obstacles": f"random {study.get('size')}x{study.get('size')} wall maps",
            "transfer": f"{study.get('map')} -> {study.get('to')}"}.get(study["study"], study.get("map", ""))
    return (f"study {study['study']}: {what}, {study['backend']} backend, {len(study['seeds'])} seeds, "
            f"{study['episodes']} episodes (checkpoint every {study['every']})")


def study_figure(study, path):
    """Draw ``study`` (the JSON object) into the PNG ``path``; returns what was drawn."""
    fig = figure(7.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    xs = [p["x"] for p in study["points"]]
    span = (max(xs) - min(xs)) or 1.0
    drawn = {}
    for measure, (colour, marker, label, shift) in SERIES.items():
        pts = [(p["x"], p[measure]) for p in study["points"] if p[measure]["mean"] is not None]
        drawn[measure] = [(x, s["mean"]) for x, s in pts]
        if not pts:
            continue
        x = [x + shift * span for x, _ in pts]
        y = [s["mean"] for _, s in pts]
        err = [[s["mean"] - s["min"] for _, s in pts], [s["max"] - s["mean"] for _, s in pts]]
        ax.errorbar(x, y, yerr=err, color=colour, marker=marker, capsize=4, label=label, linestyle="-")
        for xi, (_, s) in zip(x, pts):
            ax.annotate(f"{s['reached']}/{s['runs']}", (xi, s["max"]), textcoords="offset points",
                        xytext=(0, 4), ha="center", fontsize=SMALL, color=colour)
    if study["study"] == "transfer":
        ax.set_xticks(xs, [p["label"] for p in study["points"]])
    ax.set_xlabel(XLABELS.get(study["study"], study["study"]), fontsize=LABEL)
    ax.set_ylabel("episodes to convergence", fontsize=LABEL)
    ax.tick_params(labelsize=TICK)
    ax.set_title(_title(study), fontsize=TITLE - 2, wrap=True)
    if any(drawn.values()):
        ax.legend(fontsize=SMALL)
    else:
        ax.text(0.5, 0.5, "no run converged", transform=ax.transAxes, ha="center", fontsize=LABEL)
    ax.grid(alpha=0.3)
    fig.savefig(path)
    return drawn
