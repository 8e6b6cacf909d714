"""The flow's ``paths`` step: the greedy path of the flow's table from every free cell (docs/spec.md
section 11.4, ``qaccel paths`` on the model), written to ``paths.json`` (the ``qaccel paths --json``
object) and drawn in ``paths.png``; its result is the report's section "Path planning"."""

import json
import time

from qaccel.pictures.paths import paths_picture
from qaccel.report.paths import planning_of
from qaccel.runs.paths import paths_job
from qaccel.tools import say

#: The files the step writes under the flow's folder.
JSON, PICTURE = "paths.json", "paths.png"


def step_paths(i):
    """Reads ``grid``, ``qtable``, ``outdir``; returns a :class:`qaccel.report.paths.PathPlanning`. A map
    from which no free cell reaches E is recorded (no optimal fraction), not refused."""
    say("greedy paths from every free cell (the model, docs/spec.md section 11.4) ...")
    t0 = time.perf_counter()
    q = i.qtable.q
    result = paths_job("model", i.grid, q, require_goal=False)
    (i.outdir / JSON).write_text(json.dumps(result.as_json()) + "\n")
    paths_picture(i.grid, q, result.plan, i.outdir / PICTURE)
    return planning_of(result, JSON, PICTURE, time.perf_counter() - t0)
