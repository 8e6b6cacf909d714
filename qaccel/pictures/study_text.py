"""The plot of a study as plain text (docs/spec.md section 12), for ``report.md`` and the README.

:func:`study_chart` draws what :func:`qaccel.pictures.study.study_figure` draws, one line a point and
measure: the point's x, the mean episodes to convergence with the least and the most ``[min, max]``
over the seeds that converged and how many did (``reached/runs``), and a bar on an axis from 0 to the
run's episodes: ``-`` from the least to the most, ``[`` and ``]`` at its ends, ``*`` at the mean.
A point where no seed converged says ``none 0/RUNS`` and has no bar. The chart's own text has no
``<``, ``>`` or ``&``, so the README can quote it in a ``<pre>`` block with figure markers.
"""

#: Characters of a bar, 0 .. the run's episodes.
WIDTH = 40
#: Measure -> its heading (the convergence it counts; docs/spec.md section 12.1).
HEADINGS = {"policy": "policy: at least {optimal} of the starts optimal from then on",
            "value": "values: every later largest |Q change| below {q_tol}"}
#: What x is, by study: the x axis of the chart and of study.png (qaccel.pictures.study).
XLABELS = {"alpha": "alpha (learning rate)", "gamma": "gamma (discount)",
           "epsilon-decay": "epsilon decay per episode", "obstacles": "walls (mean over the seeds' maps)",
           "transfer": "starting table"}


def _column(episodes, total, width):
    """The bar column of ``episodes`` on an axis of ``width`` characters for 0 .. ``total``."""
    return round(episodes * width / total) if total else 0


def bar(s, total, width=WIDTH):
    """The bar (``width`` + 1 characters) of one measure's stats ``s`` (mean, min, max) on 0 .. ``total``."""
    cells = [" "] * (width + 1)
    lo, hi = _column(s["min"], total, width), _column(s["max"], total, width)
    for c in range(lo, hi + 1):
        cells[c] = "-"
    cells[lo], cells[hi] = "[", "]"
    cells[_column(s["mean"], total, width)] = "*"
    return "".join(cells)


def _key(study, p):
    """The row's name of point ``p``: its x (and density), or for transfer its label."""
    if study["study"] == "transfer":
        return p["label"]
    x = p["x"] if isinstance(p["x"], int) else f"{p['x']:g}"
    return f"{x} (density {p['density']:g})" if "density" in p else str(x)


def _numbers(s):
    if s["mean"] is None:
        return f"none {s['reached']}/{s['runs']}"
    return f"{s['mean']:.1f} [{s['min']}, {s['max']}] {s['reached']}/{s['runs']}"


def study_chart(study, width=WIDTH):
    """The text chart of ``study`` (the JSON object of :mod:`qaccel.runs.study`) as a list of lines:
    a title, then for each measure a heading and one line a point, then the axis (0 .. episodes)."""
    total = study["episodes"]
    keys = [_key(study, p) for p in study["points"]]
    kw = max(len(k) for k in keys)
    cells = {m: [_numbers(p[m]) for p in study["points"]] for m in HEADINGS}
    nw = max(len(c) for col in cells.values() for c in col)
    xname = XLABELS.get(study["study"], study["study"])
    lines = [f"study {study['study']}: episodes to convergence against x = {xname}",
             "mean [min, max] over the seeds that converged, converged/seeds"]
    for measure, heading in HEADINGS.items():
        lines.append(heading.format(optimal=study["optimal"], q_tol=study["q_tol"]))
        for key, text, p in zip(keys, cells[measure], study["points"]):
            row = f"  {key:<{kw}}  {text:<{nw}}"
            if p[measure]["mean"] is not None:
                row += f"  |{bar(p[measure], total, width)}|"
            lines.append(row.rstrip())
    lines.append(" " * (2 + kw + 2 + nw + 2 + 1) + "0" + str(total).rjust(width) + " episodes")
    return lines
