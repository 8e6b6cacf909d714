"""Signals over clock cycles as a timing diagram (the thesis's Figs 3.15-3.17, drawn from a VCD).

:func:`draw_waveform` takes rows of per-cycle values (:class:`Row`, e.g. from
:meth:`qaccel.pictures.vcd.Waves.cycles`) and draws them as GTKWave would:
the clock as a square wave, 1-bit signals as levels, buses as hexagons with
their value written in. Cycle k is drawn from x = k to x = k + 1 and ends
with a rising edge of the clock at x = k + 1 (the edge that registers what
the cycle computed), the numbering of docs/spec.md section 8.2 (cycle 0 has
``start`` = 1). A value of None is drawn as an empty (don't care) slot.
"""

from dataclasses import dataclass, field
from pathlib import Path

from .canvas import LABEL, SMALL, TICK, TITLE, figure

#: Colours: levels and bus outlines, bus fill, don't-care slots, the clock.
LINE, FILL, BLANK, CLOCK = "#1f4e79", "#e8f1fa", "#eeeeee", "#444444"


@dataclass
class Row:
    """One signal: ``label`` (name and meaning), ``values`` one per cycle of the window,
    ``kind`` ``"clock"``, ``"bit"`` or ``"bus"``, and ``text`` the function that writes a bus value."""

    label: str
    values: list
    kind: str = "bus"
    text: object = str


@dataclass
class Mark:
    """A cycle to point at: shaded, with ``text`` above the diagram."""

    cycle: int
    text: str
    colour: str = "#ffd92f"


@dataclass
class Waveform:
    """What :func:`draw_waveform` drew: the cycles ``first`` .. ``first + n - 1`` and ``rows[label]`` the
    values of each row (as given)."""

    path: str
    first: int
    cycles: int
    rows: dict = field(default_factory=dict)
    marks: list = field(default_factory=list)


def _runs(values):
    """``[(start index, end index exclusive, value), ...]`` of equal consecutive values."""
    out, start = [], 0
    for i in range(1, len(values) + 1):
        if i == len(values) or values[i] != values[start]:
            out.append((start, i, values[start]))
            start = i
    return out


def _bus(ax, y, x0, x1, value, text, height):
    """One bus run from x0 to x1 at level y: a hexagon with the value in it, or a grey slot for None."""
    slope = min(0.12, (x1 - x0) / 4)
    top, bottom, mid = y + height / 2, y - height / 2, y
    xs = [x0, x0 + slope, x1 - slope, x1, x1 - slope, x0 + slope, x0]
    ys = [mid, top, top, mid, bottom, bottom, mid]
    if value is None:
        ax.fill(xs, ys, facecolor=BLANK, edgecolor="#bbbbbb", linewidth=0.8, hatch="///")
        return
    ax.fill(xs, ys, facecolor=FILL, edgecolor=LINE, linewidth=1.1)
    label = text(value)
    size = SMALL if len(label) * 0.07 < (x1 - x0) * ax.figure.get_figwidth() / ax.get_xlim()[1] else 6.5
    ax.text((x0 + x1) / 2, mid, label, ha="center", va="center", fontsize=size, color="#111111",
            clip_on=True)


def draw_waveform(rows, first, path, title, marks=(), note=None, cycle_inches=0.7):
    """Draw ``rows`` (:class:`Row`, all the same length n) for cycles ``first`` .. ``first + n - 1`` to
    ``path`` (PNG), ``cycle_inches`` wide per cycle; ``marks`` (:class:`Mark`) shade single cycles;
    ``note`` is a line under the cycle axis. Returns the :class:`Waveform`."""
    n = len(rows[0].values)
    if any(len(r.values) != n for r in rows):
        raise ValueError("draw_waveform: rows of different lengths")
    label = 0.3 + 0.075 * max(len(r.label) for r in rows)          # inches for the row labels
    top = 0.12 + 0.22 * (title.count("\n") + 1) + (0.5 if len(marks) > 1 else 0.3 if marks else 0)
    bottom = 0.55 + (0.2 if note else 0)
    width = min(15.0, label + 0.2 + cycle_inches * n)
    height = top + bottom + 0.42 * len(rows)
    fig = figure(width, height, layout=None)          # fixed margins: a layout engine would draw it twice
    fig.subplots_adjust(left=label / width, right=1 - 0.2 / width, bottom=bottom / height, top=1 - top / height)
    ax = fig.subplots()
    level = 0.62                                     # height of a high level / a bus, in row units
    for i, mark in enumerate(marks):
        x = mark.cycle - first
        ax.axvspan(x, x + 1, color=mark.colour, alpha=0.35, linewidth=0)
        ax.text(x + 0.5, 1.0 + 0.045 * (i % 2), mark.text, ha="center", va="bottom", fontsize=SMALL,
                color="#333333", transform=ax.get_xaxis_transform(),
                bbox=dict(facecolor=mark.colour, alpha=0.6, linewidth=0, pad=1.5))
    for i, row in enumerate(rows):
        y = -i
        if row.kind == "clock":
            xs, ys = [], []
            for k in range(n):
                xs += [k, k, k + 0.5, k + 0.5]
                ys += [y - level / 2, y + level / 2, y + level / 2, y - level / 2]
            xs.append(n)
            ys.append(y - level / 2)
            ax.plot(xs, ys, color=CLOCK, linewidth=1.2)
        elif row.kind == "bit":
            for k0, k1, v in _runs(row.values):
                if v is None:
                    _bus(ax, y, k0, k1, None, str, level)
                    continue
                yv = y + (level / 2 if v else -level / 2)
                ax.plot([k0, k1], [yv, yv], color=LINE, linewidth=1.6)
                if v:
                    ax.fill_between([k0, k1], y - level / 2, yv, color=FILL, linewidth=0)
                if k0 > 0 and row.values[k0 - 1] is not None:
                    ax.plot([k0, k0], [y - level / 2, y + level / 2], color=LINE, linewidth=1.6)
        else:
            for k0, k1, v in _runs(row.values):
                _bus(ax, y, k0, k1, v, row.text, level)
    for k in range(1, n):                            # the rising edges that end each cycle
        ax.axvline(k, color="#cccccc", linewidth=0.6, zorder=0)
    ax.set_xlim(0, n)
    ax.set_ylim(-len(rows) + 0.4, 0.75)
    ax.set_yticks([-i for i in range(len(rows))])
    ax.set_yticklabels([r.label for r in rows], fontsize=TICK)
    ax.set_xticks([k + 0.5 for k in range(n)])
    ax.set_xticklabels([str(first + k) for k in range(n)], fontsize=SMALL)
    ax.set_xlabel("clock cycle (cycle 0: start = 1; each cycle ends with the rising edge at its right)"
                  + (f"\n{note}" if note else ""), fontsize=LABEL)
    ax.tick_params(axis="both", length=0)
    for side in ("top", "right", "left"):
        ax.spines[side].set_visible(False)
    ax.set_title(title, fontsize=TITLE, pad=(22 if len(marks) < 2 else 36) if marks else 6)
    fig.savefig(Path(path))
    return Waveform(path=str(path), first=first, cycles=n, rows={r.label: list(r.values) for r in rows},
                    marks=[(m.cycle, m.text) for m in marks])
