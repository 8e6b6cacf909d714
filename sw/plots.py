"""Pictures of a training run: the learning curve (thesis Fig 3.10) and the greedy path (Fig 3.11/3.12).

matplotlib is imported inside the functions, so importing this module costs
nothing; figures are drawn with the object API on an Agg canvas (no pyplot,
no global state, and about half of pyplot's import time).
"""

from qaccel.tiles import Tile

from .env import default_max_steps
from .model import run

#: One colour a tile code, in code order (W, the wall of docs/spec.md section 11.1, the darkest).
TILE_COLOURS = {Tile.S: "#9ecae1", Tile.T: "#f7fbff", Tile.O: "#636363", Tile.E: "#74c476", Tile.W: "#4d3b2a"}


def _figure(width, height):
    """A matplotlib Figure of ``width`` x ``height`` inches on an Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def learning_curve(result, path):
    """Write a PNG of ``result.avg_reward_per_1000`` (a :class:`sw.train.TrainResult`) to ``path``."""
    counts = [c for c, _ in result.avg_reward_per_1000]
    means = [m for _, m in result.avg_reward_per_1000]
    fig = _figure(6, 3.5)
    ax = fig.subplots()
    ax.plot(counts, means, marker="o", markersize=3)
    ax.set_xlabel("episodes")
    ax.set_ylabel("average reward per 1000 episodes")
    cfg = result.config
    if cfg is not None:
        ax.set_title(f"{cfg.algo}, {'slippery' if cfg.slippery else 'deterministic'}, "
                     f"{cfg.episodes} episodes", fontsize=10)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.14, top=0.9)
    fig.savefig(path)


def greedy_trace(grid, q, max_steps=None):
    """Positions ``[(a, b), ...]`` of the deterministic greedy rollout from the start, the start first,
    and the episode record as a dict (:meth:`qaccel.record.Record.as_dict`)."""
    max_steps = default_max_steps(grid) if max_steps is None else max_steps
    trace = []
    record = run(grid, q, 1, max_steps, trace=trace)[0].as_dict()
    return [tuple(grid.start)] + [(t.a, t.b) for t in trace], record


def map_path(grid, q, path, max_steps=None):
    """Write a PNG of ``grid`` with the deterministic greedy path of ``q`` from the start to ``path``.

    ``max_steps`` bounds the rollout (None: :func:`sw.env.default_max_steps`).
    Returns the episode record of the rollout.
    """
    cells, record = greedy_trace(grid, q, max_steps)
    side = max(2.5, min(8.0, 0.5 * max(grid.rows, grid.cols)))
    fig = _figure(side * grid.cols / max(grid.rows, grid.cols) + 0.6, side + 0.6)
    ax = fig.subplots()
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap([TILE_COLOURS[t] for t in Tile])
    ax.imshow(grid.tiles, cmap=cmap, vmin=-0.5, vmax=len(Tile) - 0.5)
    if max(grid.rows, grid.cols) <= 16:
        for a in range(grid.rows):
            for b in range(grid.cols):
                ax.text(b - 0.42, a - 0.42, Tile(int(grid.tiles[a, b])).name, ha="left", va="top",
                        fontsize=7, color="#333333")
    ys = [a for a, _ in cells]
    xs = [b for _, b in cells]
    ax.plot(xs, ys, color="#d62728", linewidth=2, marker="o", markersize=4, alpha=0.8)
    ax.set_xticks(range(grid.cols))
    ax.set_yticks(range(grid.rows))
    ax.set_xticks([x - 0.5 for x in range(1, grid.cols)], minor=True)
    ax.set_yticks([y - 0.5 for y in range(1, grid.rows)], minor=True)
    ax.grid(which="minor", color="#999999", linewidth=0.5)
    ax.tick_params(which="both", length=0, labelsize=7)
    ax.set_title(f"greedy path: last tile {record['last_tile']} after {record['steps']} steps", fontsize=9)
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.06, top=0.9)
    fig.savefig(path)
    return record


def success_per_block(records, block=1000):
    """``[(episode count, success rate), ...]`` per block of ``block`` episodes of ``records``
    (:class:`qaccel.record.Record`); a shorter last block is averaged over its own length."""
    out = []
    for start in range(0, len(records), block):
        chunk = records[start:start + block]
        out.append((start + len(chunk), sum(r.reward for r in chunk) / len(chunk)))
    return out


def success_curve(records, path, title=None):
    """Write a PNG of the success rate per 1000 episodes of ``records`` (a learning run's) to ``path``."""
    points = success_per_block(records)
    fig = _figure(6, 3.5)
    ax = fig.subplots()
    ax.plot([c for c, _ in points], [m for _, m in points], marker="o", markersize=3)
    ax.set_xlabel("episodes")
    ax.set_ylabel("success rate per 1000 episodes")
    ax.set_ylim(-0.02, 1.02)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.14, top=0.9)
    fig.savefig(path)
    return points
