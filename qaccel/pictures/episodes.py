"""Episodes drawn from the accelerator's per-step trace (thesis Figs 3.11 and 3.12), and where the agent goes.

The trace is a list of steps with the fields of :class:`sw.model.Step`
(``episode``, ``step``, ``a``, ``b`` after the move, the executed ``action``,
``tile``, and ``chosen``, the action before the slip), as
:func:`qaccel.backends.amaranth.inference.simulate_amaranth` reads them from the gateware's
``trace`` port.

- :func:`episode_path`: one episode on the map. The path runs through the
  cell centres from the start, coloured by step number (each step a little
  offset, so a cell crossed twice shows two lines); a slip (executed action
  other than the chosen one) is a diamond on the move made and a dashed arrow
  for the move chosen; a bump into the wall is a bar at the wall.
- :func:`visitation`: a heat map of how often each cell was occupied over
  many episodes (the start of every episode and every position after a step).
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from qaccel.actions import action_set
from qaccel.tiles import Tile

from .canvas import LABEL, SMALL, TICK, cell_lines, draw_tiles, grid_figure, letter_size

#: Colours of the marks: slip, chosen move, bump, start, end.
SLIP, CHOSEN, BUMP, START, END = "#d62728", "#444444", "#9467bd", "#1f77b4", "#111111"


@dataclass
class EpisodePath:
    """What :func:`episode_path` drew: ``positions`` the start and the position after every step;
    ``chosen`` and ``executed`` the actions of each step; ``slips`` and ``bumps`` the step numbers
    (1-based) that slipped or bumped into the wall."""

    path: str
    episode: int
    steps: int
    last_tile: str
    positions: list
    chosen: list
    executed: list
    slips: list = field(default_factory=list)
    bumps: list = field(default_factory=list)


@dataclass
class Visits:
    """What :func:`visitation` drew: ``counts[a][b]``, over ``episodes`` episodes and ``steps`` steps."""

    path: str
    episodes: int
    steps: int
    counts: list


def episode_steps(trace, episode):
    """The steps of ``episode`` in ``trace``, in order."""
    return [t for t in trace if t.episode == episode]


def pick_episodes(records, trace):
    """``{"O": i, "E": j}``: an episode of ``records`` ending on an obstacle and one reaching the goal,
    each the shortest with at least one slip in ``trace`` (the shortest of all if none slipped; the
    earliest on a tie). A key is missing if no episode ended so."""
    slipped = {t.episode for t in trace if t.chosen != t.action}
    out = {}
    for name in ("O", "E"):
        ends = [r for r in records if _tile_name(r.last_tile) == name]
        if ends:
            pool = [r for r in ends if r.episode in slipped] or ends
            out[name] = min(pool, key=lambda r: (r.steps, r.episode)).episode
    return out


def _tile_name(tile):
    return tile if isinstance(tile, str) else Tile(tile).name


def _offset(i):
    """A small offset of the i-th point, so repeated moves through a cell stay apart (cell units)."""
    return 0.05 * ((i * 3) % 7 - 3), 0.05 * ((i * 5) % 7 - 3)


def episode_path(grid, steps, path, title=None, n_actions=4):
    """Write the path of one episode (its ``steps`` from the trace, in order) on ``grid`` to ``path``;
    return the :class:`EpisodePath` drawn."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D

    if not steps:
        raise ValueError("episode_path: no steps")
    acts = action_set(n_actions)
    pos = [tuple(grid.start)] + [(t.a, t.b) for t in steps]
    data = EpisodePath(path=str(path), episode=steps[0].episode, steps=len(steps), last_tile=Tile(steps[-1].tile).name,
                       positions=pos, chosen=[t.chosen for t in steps], executed=[t.action for t in steps],
                       slips=[t.step for t in steps if t.chosen != t.action],
                       bumps=[t.step for t, at in zip(steps, pos) if (t.a, t.b) == at])
    end = {"O": "ends on an obstacle", "E": "reaches the goal"}.get(data.last_tile, f"cut on {data.last_tile}")
    slips = f"{len(data.slips)} slip{'' if len(data.slips) == 1 else 's'}"
    fig, ax, cax = grid_figure(grid, title or f"episode {data.episode}: {end} after {data.steps} steps, {slips}",
                               legend_rows=2, per_cell=1.1, lo=3.6, hi=7.5, min_width=6.4)
    draw_tiles(ax, grid)
    xy = [(b + _offset(i)[0], a + _offset(i)[1]) for i, (a, b) in enumerate(pos)]
    segs = [[xy[i], xy[i + 1]] for i in range(len(steps))]
    norm = Normalize(1, max(2, len(steps)))
    lines = LineCollection(segs, cmap="viridis", norm=norm, linewidths=2.4, zorder=3)
    lines.set_array(np.arange(1, len(steps) + 1))
    ax.add_collection(lines)
    for i, t in enumerate(steps):
        (a0, b0), (x0, y0) = pos[i], xy[i]
        if (t.a, t.b) == (a0, b0):                      # a bump: the move hits the wall
            da, db = acts.deltas[t.action]
            ax.plot([x0, x0 + 0.3 * db], [y0, y0 + 0.3 * da], color=BUMP, linewidth=2.2, zorder=4,
                    solid_capstyle="butt")
            ax.plot([x0 + 0.3 * db], [y0 + 0.3 * da], marker="|" if db else "_", markersize=11,
                    markeredgewidth=2.4, color=BUMP, zorder=4)
        if t.chosen != t.action:                        # a slip: the move chosen, and the one made
            da, db = acts.deltas[t.chosen]
            ax.annotate("", xy=(x0 + 0.3 * db, y0 + 0.3 * da), xytext=(x0, y0), zorder=5,
                        arrowprops=dict(arrowstyle="->", color=CHOSEN, linestyle="--", linewidth=1.3))
            (x1, y1) = xy[i + 1]
            ax.plot([(x0 + x1) / 2 if (x0, y0) != (x1, y1) else x0 + 0.15 * acts.deltas[t.action][1]],
                    [(y0 + y1) / 2 if (x0, y0) != (x1, y1) else y0 + 0.15 * acts.deltas[t.action][0]],
                    marker="D", markersize=6, color=SLIP, zorder=6, linestyle="none")
    ax.plot(*xy[0], marker="o", markersize=11, markerfacecolor="none", markeredgecolor=START,
            markeredgewidth=2.2, zorder=6)
    ax.plot(*xy[-1], marker="X", markersize=12, color=END, markeredgecolor="white", zorder=7)
    if len(steps) <= 30 and letter_size(grid):
        for i, (x, y) in enumerate(xy[1:], start=1):
            ax.text(x + 0.07, y - 0.07, str(i), fontsize=7, color="#222222", zorder=8)
    cell_lines(ax, grid)
    bar = fig.colorbar(lines, cax=cax)
    bar.set_label("step", fontsize=LABEL)
    bar.ax.tick_params(labelsize=SMALL)
    handles = [Line2D([], [], color=START, marker="o", markerfacecolor="none", linestyle="none", label="start"),
               Line2D([], [], color=END, marker="X", linestyle="none", label="end"),
               Line2D([], [], color=SLIP, marker="D", linestyle="none", label="slip: move made"),
               Line2D([], [], color=CHOSEN, linestyle="--", label="move chosen (before the slip)"),
               Line2D([], [], color=BUMP, linewidth=2.2, label="bump into the wall")]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=3, fontsize=SMALL, frameon=False)
    fig.savefig(Path(path))
    return data


def visit_counts(grid, trace, episodes):
    """Occupations per cell: ``episodes`` starts at the start cell, plus every position after a step."""
    counts = np.zeros((grid.rows, grid.cols), dtype=np.int64)
    counts[tuple(grid.start)] += episodes
    for t in trace:
        counts[t.a, t.b] += 1
    return counts


def visitation(grid, trace, episodes, path, title=None):
    """Write the heat map of the cells occupied in ``trace`` (``episodes`` episodes) to ``path``;
    return the :class:`Visits` drawn."""
    from matplotlib.colors import LogNorm

    counts = visit_counts(grid, trace, episodes)
    fig, ax, cax = grid_figure(grid, title or f"visits over {episodes:,} episodes ({len(trace):,} steps)",
                               per_cell=0.9, lo=3.4, hi=7.5)
    masked = np.ma.masked_equal(counts, 0)
    image = ax.imshow(masked, cmap="magma_r", norm=LogNorm(1, max(2, counts.max())), interpolation="nearest")
    ax.set_facecolor("#ffffff")
    size = letter_size(grid)
    for a in range(grid.rows):
        for b in range(grid.cols):
            t = Tile(int(grid.tiles[a, b]))
            if size:
                dark = counts[a, b] > counts.max() ** 0.6
                ax.text(b - 0.44, a - 0.44, t.name, ha="left", va="top", fontsize=size, fontweight="bold",
                        color="white" if dark else "#222222")
                if max(grid.rows, grid.cols) <= 12:
                    ax.text(b, a + 0.12, f"{counts[a, b]:,}", ha="center", va="center", fontsize=TICK,
                            color="white" if dark else "#222222")
            if t == Tile.O:
                ax.add_patch(_hatch(a, b))
    cell_lines(ax, grid)
    bar = fig.colorbar(image, cax=cax)
    bar.set_label("visits (log scale; hatched: obstacle)", fontsize=LABEL)
    bar.ax.tick_params(labelsize=SMALL)
    fig.savefig(Path(path))
    return Visits(path=str(path), episodes=episodes, steps=len(trace), counts=counts.tolist())


def _hatch(a, b):
    from matplotlib.patches import Rectangle

    return Rectangle((b - 0.5, a - 0.5), 1, 1, fill=False, hatch="//", edgecolor="#777777", linewidth=0)
