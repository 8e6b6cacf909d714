"""``layout.png``: the routed layout drawn from its DEF, the counterpart of thesis Figure 4.11.

Cells are the placed rectangles (LEF sizes), coloured by the Yosys block they came from (fill
cells pale grey); routed wires are drawn per metal layer (metal1 ... metal6, thin lines in the
layer's colour), the vdd/gnd stripes as wide bars, the I/O pins as dots on the die edge; each
block's name sits at the centre of its cells. Drawn with matplotlib (Agg).
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

#: Line colour per routing layer.
LAYER_COLOURS = {"metal1": "#1f77b4", "metal2": "#d62728", "metal3": "#2ca02c", "metal4": "#9467bd",
                 "metal5": "#ff7f0e", "metal6": "#8c564b"}


def draw(d, instances, macros, path, title, blocks=None):
    """Draw the :class:`~qaccel.layout.deffile.Def` ``d`` into ``path`` (PNG).
    ``instances``: ``{instance: (Yosys name, type, block)}``; ``blocks``: the per-block table
    (label positions) or None."""
    names = sorted({b for _, _, b in instances.values()})
    cmap = plt.get_cmap("tab20", max(len(names), 1))
    colour = {b: cmap(k) for k, b in enumerate(names)}
    x1, y1, x2, y2 = d.die
    width = 11.0
    fig, ax = plt.subplots(figsize=(width, width * (y2 - y1) / (x2 - x1) + 1.2), dpi=150)
    rects, faces = [], []
    for c in d.components:
        w, h = macros.get(c.macro, (0.8, 10.0))
        rects.append(Rectangle((c.x, c.y), w, h))
        faces.append(colour[instances[c.name][2]] if c.name in instances else (0.92, 0.92, 0.92, 1.0))
    ax.add_collection(PatchCollection(rects, facecolors=faces, edgecolors=(0, 0, 0, 0.15), linewidths=0.1))
    for layer, col in LAYER_COLOURS.items():
        segs = [((w.x1, w.y1), (w.x2, w.y2)) for w in d.wires if w.layer == layer]
        if segs:
            ax.add_collection(LineCollection(segs, colors=col, linewidths=0.3, alpha=0.7,
                                             label=f"{layer} ({sum(w.length for w in d.wires if w.layer == layer) / 1e3:.1f} mm)"))
    for w in d.power:
        ax.add_patch(Rectangle((min(w.x1, w.x2) - w.width / 2, min(w.y1, w.y2)), w.width + abs(w.x2 - w.x1),
                               abs(w.y2 - w.y1) or w.width, color="#555555", alpha=0.35, lw=0))
    ax.scatter([(p.rect[0] + p.rect[2]) / 2 for p in d.pins], [(p.rect[1] + p.rect[3]) / 2 for p in d.pins], s=3,
               color="black", zorder=5, label=f"I/O pins ({len(d.pins)})")
    for b, row in (blocks or {}).items():
        if row.get("centre_um") and row["instances"] >= 8 and not b.startswith("(fanout"):
            ax.text(*row["centre_um"], b, ha="center", va="center", fontsize=7, weight="bold", zorder=6,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": colour.get(b, "k"), "alpha": 0.8})
    ax.add_patch(Rectangle((x1, y1), x2 - x1, y2 - y1, fill=False, lw=0.8, color="black"))
    ax.set_xlim(x1 - 1, x2 + 1)
    ax.set_ylim(y1 - 1, y2 + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("µm")
    ax.set_ylabel("µm")
    ax.set_title(title, fontsize=10)
    handles = [Rectangle((0, 0), 1, 1, color=colour[b]) for b in names]
    leg1 = ax.legend(handles, names, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, title="blocks",
                     title_fontsize=8, frameon=False)
    ax.add_artist(leg1)
    ax.legend(loc="lower left", bbox_to_anchor=(1.01, 0.0), fontsize=7, title="routing", title_fontsize=8,
              frameon=False)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
