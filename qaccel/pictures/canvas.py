"""A matplotlib Figure on an Agg canvas, and the grid drawn with its tiles.

matplotlib is imported inside the functions: the object API on an Agg canvas
(no pyplot, no global state), as :mod:`sw.plots` does.
"""

from qaccel.tiles import Tile
from sw.plots import TILE_COLOURS

#: Font sizes (points) at dpi 100: readable when the PNG is shown at its own size.
TITLE, LABEL, TICK, SMALL = 11, 10, 9, 8


def figure(width, height, dpi=100, layout="constrained"):
    """A matplotlib Figure of ``width`` x ``height`` inches on an Agg canvas (constrained layout)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def wrap(text, width_inches, size=TITLE):
    """``text`` broken into lines that fit ``width_inches`` at font ``size`` (about 0.55 em per character)."""
    import textwrap

    chars = max(20, int(width_inches * 72 / (0.55 * size)))
    return "\n".join(textwrap.wrap(text, chars)) if len(text) > chars else text


def grid_inches(grid, per_cell=0.62, lo=2.6, hi=8.0):
    """(width, height) in inches of a grid's axes: ``per_cell`` per cell, the longer side within [lo, hi]."""
    side = max(lo, min(hi, per_cell * max(grid.rows, grid.cols)))
    scale = side / max(grid.rows, grid.cols)
    return grid.cols * scale, grid.rows * scale


def grid_figure(grid, title, legend_rows=0, per_cell=0.62, lo=2.6, hi=8.0, min_width=4.6):
    """A figure for one grid: ``(fig, ax, cax)`` with the grid's axes (``grid_inches``), a colorbar axes
    right of it, the ``title`` (wrapped) above and room for ``legend_rows`` rows of a figure legend below.
    Fixed margins in inches, no layout engine (which would draw every picture twice)."""
    w, h = grid_inches(grid, per_cell, lo, hi)
    left, right = 0.75, 1.3                       # tick and axis labels; the colorbar and its label
    width = max(min_width, left + w + right)
    title = wrap(title, width)
    top = 0.25 + 0.2 * (title.count("\n") + 1)
    bottom = 0.62 + (0.1 + 0.2 * legend_rows if legend_rows else 0)
    height = top + h + bottom
    fig = figure(width, height, layout=None)
    ax = fig.add_axes([left / width, bottom / height, w / width, h / height])
    cax = fig.add_axes([(left + w + 0.2) / width, (bottom + 0.05 * h) / height, 0.17 / width, 0.9 * h / height])
    ax.set_title(title, fontsize=TITLE)
    return fig, ax, cax


def letter_size(grid):
    """Font size of the tile letters: smaller cells, smaller letters (None: too small to letter)."""
    n = max(grid.rows, grid.cols)
    return None if n > 24 else (SMALL if n > 10 else TICK)


def draw_tiles(ax, grid, colours=True, letters=True, letter_colour="#222222"):
    """Draw ``grid`` on ``ax`` in data coordinates (cell (a, b) centred at x = b, y = a, row 0 on top):
    the tile colours (``colours``), the tile letters in each cell's corner, the cell lines and ticks."""
    from matplotlib.colors import ListedColormap

    if colours:
        cmap = ListedColormap([TILE_COLOURS[t] for t in Tile])
        ax.imshow(grid.tiles, cmap=cmap, vmin=-0.5, vmax=len(Tile) - 0.5, interpolation="nearest")
    size = letter_size(grid)
    if letters and size:
        for a in range(grid.rows):
            for b in range(grid.cols):
                t = Tile(int(grid.tiles[a, b]))
                ax.text(b - 0.44, a - 0.44, t.name, ha="left", va="top", fontsize=size,
                        color="white" if t == Tile.O else letter_colour, fontweight="bold")
    cell_lines(ax, grid)


def cell_lines(ax, grid):
    """Thin lines between the cells, ticks at every cell (every 4th on a large grid), axis labels."""
    ax.set_xlim(-0.5, grid.cols - 0.5)
    ax.set_ylim(grid.rows - 0.5, -0.5)
    step = 1 if max(grid.rows, grid.cols) <= 16 else 4
    ax.set_xticks(range(0, grid.cols, step))
    ax.set_yticks(range(0, grid.rows, step))
    ax.set_xticks([x - 0.5 for x in range(1, grid.cols)], minor=True)
    ax.set_yticks([y - 0.5 for y in range(1, grid.rows)], minor=True)
    ax.grid(which="minor", color="#888888", linewidth=0.6)
    ax.tick_params(which="both", length=0, labelsize=TICK)
    ax.set_xlabel("column b", fontsize=LABEL)
    ax.set_ylabel("row a", fontsize=LABEL)
    ax.set_aspect("equal")


def terminal(grid, a, b):
    """True on an O, E or W cell: the episode ends there (or, on a wall, no agent ever stands there),
    so no action is taken from it."""
    return Tile(int(grid.tiles[a, b])) in (Tile.O, Tile.E, Tile.W)
