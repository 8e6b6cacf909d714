"""The greedy paths from every cell as a picture (docs/spec.md section 11.4, ``qaccel paths``).

:func:`paths_picture` draws two panels of one map. Left: the tiles (walls and obstacles drawn, the
goals starred), the greedy action of every free cell as an arrow (the argmax of its row, the lowest
code on a tie), and a red outline on every free cell whose greedy path is not optimal (it fails, or
it reaches E in more steps than the shortest). Right: a heat map of every free cell's path-length
excess, its length minus the breadth-first shortest (0: optimal), failed paths in a colour of their
own, walls, obstacles and goals in their tile colours.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qaccel.actions import action_set
from qaccel.maps.cells import row_letters
from qaccel.tiles import Tile
from qaccel.word import greedy_actions

from .canvas import LABEL, SMALL, TILE_COLOURS, TITLE, cell_lines, figure, grid_inches, letter_size, wrap

#: Colours: a wall, the arrows, the not-optimal outline, a failed path, the goal's star.
ARROW, NOT_OPTIMAL, FAILED, GOAL = "#111111", "#d62728", "#7b3294", "#1a7a1a"
WALL = TILE_COLOURS[Tile.W]
#: The excess colour map, from 0 (optimal) upwards.
EXCESS = ("#ffffff", "#fdd49e", "#fc8d59", "#b30000")


@dataclass
class PathsPicture:
    """What :func:`paths_picture` drew. Per state s = a * cols + b: ``greedy[s]`` the arrow's action
    code (None off the free cells), ``excess[s]`` length - shortest of a path that reached E (None for
    a failed path and off the free cells); ``failed`` and ``not_optimal`` the free cells (a, b) so marked
    (every failed cell is not optimal); ``goals`` the E cells."""

    path: str
    greedy: list
    excess: list
    failed: list
    not_optimal: list
    goals: list


def paths_data(grid, q, plan):
    """The :class:`PathsPicture` fields of the table ``q`` and its :class:`sw.paths.PathPlan` ``plan`` on
    ``grid``, without drawing."""
    best = greedy_actions(q)
    greedy, excess = [None] * grid.n_states, [None] * grid.n_states
    failed, not_optimal = [], []
    for start in plan.starts:
        s = grid.state(*start.cell)
        greedy[s] = int(best[s])
        if start.length is None:
            failed.append(start.cell)
        else:
            excess[s] = start.length - start.shortest
        if not start.optimal:
            not_optimal.append(start.cell)
    goals = [(int(a), int(b)) for a, b in zip(*np.nonzero(grid.tiles == Tile.E))]
    return PathsPicture("", greedy, excess, failed, not_optimal, goals)


def _tiles(ax, grid, live):
    """The tile colours (W included) off the cells in ``live``; the letters of every cell."""
    from matplotlib.colors import ListedColormap

    colours = [TILE_COLOURS[t] for t in Tile]
    ax.imshow(np.where(live, np.nan, grid.tiles.astype(float)), cmap=ListedColormap(colours), vmin=-0.5,
              vmax=4.5, interpolation="nearest")
    size = letter_size(grid)
    if size:
        for a in range(grid.rows):
            for b in range(grid.cols):
                t = Tile(int(grid.tiles[a, b]))
                ax.text(b - 0.44, a - 0.44, t.name, ha="left", va="top", fontsize=size, fontweight="bold",
                        color="white" if t in (Tile.O, Tile.W) else "#222222")


def _policy_panel(ax, grid, data, acts):
    from matplotlib.patches import Rectangle

    live = np.array([g is not None for g in data.greedy]).reshape(grid.rows, grid.cols)
    ax.imshow(np.where(live, 0.0, np.nan), cmap="Greys", vmin=0, vmax=1, interpolation="nearest")
    _tiles(ax, grid, live)
    cells = [(a, b, data.greedy[grid.state(a, b)]) for a in range(grid.rows) for b in range(grid.cols) if live[a, b]]
    if cells:
        ys, xs, codes = zip(*cells)
        length = 0.4 if acts.n == 4 else 0.3
        ax.quiver(xs, ys, [acts.deltas[c][1] * length for c in codes], [acts.deltas[c][0] * length for c in codes],
                  angles="xy", scale_units="xy", scale=1, pivot="tail", units="xy", width=0.06, headwidth=3.2,
                  headlength=3.2, headaxislength=2.8, color=ARROW)
    for a, b in data.not_optimal:
        ax.add_patch(Rectangle((b - 0.45, a - 0.45), 0.9, 0.9, fill=False, linewidth=1.6, edgecolor=NOT_OPTIMAL))
    if data.goals:
        ys, xs = zip(*data.goals)
        ax.scatter(xs, ys, marker="*", s=140 if max(grid.rows, grid.cols) <= 16 else 40, color=GOAL,
                   edgecolors="white", linewidths=0.6, zorder=3)
    _axes(ax, grid)


def _excess_panel(ax, grid, data):
    from matplotlib.colors import LinearSegmentedColormap, ListedColormap

    live = np.array([g is not None for g in data.greedy]).reshape(grid.rows, grid.cols)
    excess = np.array([np.nan if e is None else e for e in data.excess], dtype=float).reshape(grid.rows, grid.cols)
    _tiles(ax, grid, live)
    fail = np.zeros((grid.rows, grid.cols))
    for a, b in data.failed:
        fail[a, b] = 1
    ax.imshow(np.where(fail == 1, 0.0, np.nan), cmap=ListedColormap([FAILED]), vmin=0, vmax=1,
              interpolation="nearest")
    top = max(1.0, float(np.nanmax(excess))) if np.any(~np.isnan(excess)) else 1.0
    image = ax.imshow(excess, cmap=LinearSegmentedColormap.from_list("excess", EXCESS), vmin=0, vmax=top,
                      interpolation="nearest")
    if max(grid.rows, grid.cols) <= 16:
        for s, e in enumerate(data.excess):
            if e:
                a, b = divmod(s, grid.cols)
                ax.text(b, a + 0.1, f"+{e}", ha="center", va="center", fontsize=SMALL, fontweight="bold",
                        color="white" if e > top / 2 else "#222222")
    _axes(ax, grid)
    return image


def _axes(ax, grid):
    """The cell lines, and the ticks labelled as the cells are named (rows A, B, ...; columns from 1)."""
    cell_lines(ax, grid)
    ax.set_xticklabels([str(b + 1) for b in ax.get_xticks().astype(int)])
    ax.set_yticklabels([row_letters(a) for a in ax.get_yticks().astype(int)])
    ax.set_xlabel("column", fontsize=LABEL)
    ax.set_ylabel("row", fontsize=LABEL)


def paths_picture(grid, q, plan, path, title=None):
    """Write the two panels of the :class:`sw.paths.PathPlan` ``plan`` of ``q`` on ``grid`` to ``path``
    (PNG); return the :class:`PathsPicture` drawn."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    data = paths_data(grid, q, plan)
    data.path = str(path)
    acts = action_set(len(q[0]))
    w, h = grid_inches(grid, lo=2.4, hi=6.0)
    left, gap, right, bottom = 0.7, 0.9, 1.2, 1.0
    width = left + 2 * w + gap + right
    fraction = plan.optimal_fraction
    title = wrap(title or f"greedy paths: {grid.name}, {acts.n} actions, optimal fraction "
                 + ("n/a" if fraction is None else f"{fraction:.3f}"), width)
    top = 0.35 + 0.2 * (title.count("\n") + 1) + 0.25
    height = top + h + bottom
    fig = figure(width, height, layout=None)
    ax1 = fig.add_axes([left / width, bottom / height, w / width, h / height])
    ax2 = fig.add_axes([(left + w + gap) / width, bottom / height, w / width, h / height])
    cax = fig.add_axes([(left + 2 * w + gap + 0.2) / width, (bottom + 0.05 * h) / height, 0.17 / width,
                        0.9 * h / height])
    fig.suptitle(title, fontsize=TITLE, y=1 - 0.12 / height, va="top")
    _policy_panel(ax1, grid, data, acts)
    ax1.set_title("greedy action; red: not optimal", fontsize=LABEL)
    image = _excess_panel(ax2, grid, data)
    ax2.set_title("length - shortest", fontsize=LABEL)
    bar = fig.colorbar(image, cax=cax)
    bar.set_label("extra steps", fontsize=LABEL)
    bar.ax.tick_params(labelsize=SMALL)
    handles = [Line2D([], [], color=ARROW, marker=">", markersize=7, label="greedy action"),
               Patch(facecolor="none", edgecolor=NOT_OPTIMAL, label="path not optimal"),
               Patch(facecolor=FAILED, label="path fails (obstacle, loop, step limit)"),
               Line2D([], [], color=GOAL, marker="*", linestyle="none", markersize=9, label="E: goal")]
    handles += [Patch(facecolor=c, edgecolor="#888888", label=label)
                for c, label in ((TILE_COLOURS[Tile.O], "O: obstacle"), (WALL, "W: wall"))]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=3, fontsize=SMALL, frameon=False)
    fig.savefig(Path(path))
    return data
