"""The conveyor case's success curve (docs/spec.md section 13): success rate against episodes, the mean
over seeds with a band of one standard deviation and the least-to-most range, beside the seed thesis's
Table 3 points (:data:`sw.conveyor.SEED_TABLE3`)."""

import numpy as np

from sw.conveyor import SEED_TABLE3

from .canvas import LABEL, SMALL, TITLE, figure


def curve_figure(summary, path, title):
    """Write the curve of ``summary`` (:func:`sw.conveyor_env.curve_summary`) to the PNG ``path``."""
    x = np.arange(1, summary["episodes"] + 1)
    mean, std = np.array(summary["mean"]), np.array(summary["std"])
    fig = figure(6.4, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    ax.fill_between(x, summary["min"], summary["max"], color="#c6dbef", label=f"least..most of {summary['runs']} seeds")
    ax.fill_between(x, mean - std, mean + std, color="#6baed6", label="mean +- 1 std")
    ax.plot(x, mean, color="#08519c", label="mean")
    ax.plot([m for (m, _, _) in SEED_TABLE3], [p / 100 for (_, _, p) in SEED_TABLE3], "o--", color="#d62728",
            label="seed thesis Table 3")
    ax.set_xlabel("episodes", fontsize=LABEL)
    ax.set_ylabel("success rate (catches / episodes so far)", fontsize=LABEL)
    ax.set_ylim(0, 1)
    ax.set_title(title, fontsize=TITLE - 2)
    ax.legend(loc="lower right", fontsize=SMALL)
    ax.grid(alpha=0.3)
    fig.savefig(path)
