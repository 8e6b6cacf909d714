"""The policy map of a Q-table (thesis Fig 3.9 as a picture): the greedy action of every cell on the map.

:func:`policy_map` draws the grid with its tile letters, one arrow per
non-terminal cell for the greedy action (docs/spec.md section 6: the argmax of the
row, the lowest code on a tie -- what the policy memory holds) from the
cell's centre, each cell
shaded by its row's maximum value, and ties marked: the other actions that
share the maximum as hollow arrows and a dashed outline. ``O`` and ``E`` cells
end the episode and get no arrow. 4- and 8-action tables alike.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qaccel.actions import action_set
from qaccel.tiles import Tile
from qaccel.word import greedy_actions

from .canvas import LABEL, SMALL, TILE_COLOURS, cell_lines, grid_figure, letter_size, terminal

#: Colours: the greedy arrows, the tie marks, and the shade of the row maximum (light = low).
ARROW, TIE, SHADE = "#111111", "#6a3d9a", ("#fff7e0", "#fdb863", "#e66101")


@dataclass
class PolicyMap:
    """What :func:`policy_map` drew. Per state s = a * cols + b: ``greedy[s]`` the arrow's action code
    (None on a terminal cell), ``row_max[s]`` the shade, ``ties[s]`` every action sharing the maximum
    when more than one does (non-terminal cells only)."""

    path: str
    n_actions: int
    greedy: list
    row_max: list
    ties: dict


def policy_png(npy_path):
    """The policy map's file beside a table ``Q.npy`` (or ``Q``, saved as ``Q.npy``): ``Q.policy.png``."""
    npy = Path(npy_path)
    stem = npy.name[:-4] if npy.name.endswith(".npy") else npy.name
    return npy.with_name(stem + ".policy.png")


def policy_data(grid, q):
    """The :class:`PolicyMap` fields of table ``q`` (rows*cols x 4 or 8) on ``grid``, without drawing."""
    q = np.asarray(q, dtype=np.float64)
    if q.ndim != 2 or q.shape[0] != grid.n_states or q.shape[1] not in (4, 8):
        raise ValueError(f"Q-table of shape {q.shape} for a {grid.rows}x{grid.cols} map")
    best = greedy_actions(q)
    greedy, ties = [], {}
    for a in range(grid.rows):
        for b in range(grid.cols):
            s = grid.state(a, b)
            if terminal(grid, a, b):
                greedy.append(None)
                continue
            greedy.append(int(best[s]))
            tied = tuple(int(c) for c in np.flatnonzero(q[s] == q[s].max()))
            if len(tied) > 1:
                ties[s] = tied
    return PolicyMap(path="", n_actions=q.shape[1], greedy=greedy, row_max=[float(v) for v in q.max(axis=1)],
                     ties=ties)


def _arrows(ax, cells, acts, **style):
    """Arrows from the cell centres in the directions of the action codes: ``cells`` [(a, b, code), ...]."""
    if not cells:
        return
    ys, xs, codes = zip(*cells)
    length = 0.4 if acts.n == 4 else 0.28
    u = [acts.deltas[c][1] * length for c in codes]
    v = [acts.deltas[c][0] * length for c in codes]
    ax.quiver(xs, ys, u, v, angles="xy", scale_units="xy", scale=1, pivot="tail", units="xy",
              width=0.06, headwidth=3.2, headlength=3.2, headaxislength=2.8, **style)


def policy_map(grid, q, path, title=None):
    """Write the policy map of ``q`` on ``grid`` to ``path`` (PNG); return the :class:`PolicyMap` drawn."""
    from matplotlib.colors import LinearSegmentedColormap, ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    data = policy_data(grid, q)
    data.path = str(path)
    acts = action_set(data.n_actions)
    values = np.array(data.row_max).reshape(grid.rows, grid.cols)
    live = np.array([g is not None for g in data.greedy]).reshape(grid.rows, grid.cols)

    fig, ax, cax = grid_figure(grid, title or f"policy map: {grid.name}, {acts.n} actions", legend_rows=2)
    # terminal cells in their tile colours, the others shaded by their row maximum
    ax.imshow(np.where(live, np.nan, grid.tiles.astype(float)),
              cmap=ListedColormap([TILE_COLOURS[t] for t in Tile]), vmin=-0.5, vmax=len(Tile) - 0.5,
              interpolation="nearest")
    lo, hi = (values[live].min(), values[live].max()) if live.any() else (0.0, 1.0)
    if hi == lo:
        lo, hi = lo - 0.5, hi + 0.5
    image = ax.imshow(np.where(live, values, np.nan), cmap=LinearSegmentedColormap.from_list("q", SHADE),
                      vmin=lo, vmax=hi, interpolation="nearest")
    size, n = letter_size(grid), max(grid.rows, grid.cols)
    cells = []
    for a in range(grid.rows):
        for b in range(grid.cols):
            t, s = Tile(int(grid.tiles[a, b])), grid.state(a, b)
            if size:
                ax.text(b - 0.44, a - 0.44, t.name, ha="left", va="top", fontsize=size, fontweight="bold",
                        color="white" if t == Tile.O else "#222222")
            if not live[a, b]:
                continue
            cells.append((a, b, data.greedy[s]))
            if n <= 8:
                ax.text(b + 0.47, a + 0.48, f"{data.row_max[s]:.2f}", ha="right", va="bottom", fontsize=SMALL,
                        color="#333333")
            if s in data.ties:
                ax.add_patch(Rectangle((b - 0.46, a - 0.46), 0.92, 0.92, fill=False, linestyle="--",
                                       linewidth=1.2, edgecolor=TIE))
    cell_lines(ax, grid)
    others = [(a, b, c) for a, b, g in cells for c in data.ties.get(grid.state(a, b), ()) if c != g]
    _arrows(ax, others, acts, facecolor="white", edgecolor=TIE, linewidth=1.0)
    _arrows(ax, cells, acts, color=ARROW)
    bar = fig.colorbar(image, cax=cax)
    bar.set_label("max Q of the row", fontsize=LABEL)
    bar.ax.tick_params(labelsize=SMALL)
    handles = [Line2D([], [], color=ARROW, marker=">", markersize=7, label="greedy action (lowest code on a tie)"),
               Patch(facecolor="none", edgecolor=TIE, linestyle="--", label="tie: the other maximal actions")]
    handles += [Patch(facecolor=TILE_COLOURS[t], edgecolor="#888888", label=f"{t.name}: {what}")
                for t, what in ((Tile.O, "obstacle"), (Tile.E, "goal"), (Tile.W, "wall"))
                if t != Tile.W or grid.has_walls]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=SMALL, frameon=False)
    fig.savefig(Path(path))
    return data
