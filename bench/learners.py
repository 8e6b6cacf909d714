"""The single learners side by side: the classic learner (docs/spec.md 9.6) and the pipelined one (9.9),
exact and lagged, on the thesis run.

For each of classic (lag 0), pipelined exact (lag 0, the 3-stage design) and pipelined lagged (lag 3
and lag 5, the designs of that depth): the thesis run
(thesis4x4, slippery, Table 3.4 hyperparameters, step limit 100, seed 1) on a hardware backend
(default verilator), checked equal to the fixed-point model of its lag; its cycles and updates per
cycle; the learned table's greedy success over 10,000 slippery episodes (sw.model.run, seed 12345);
and each design's OSU018 synthesis in the same script (cell area, Fmax), hence exact or lagged
updates per second. Ratios are against the classic learner of the same run.

    python bench/learners.py [--episodes N] [--backend verilator] [--out build/bench_learners]

Writes OUT/metrics.json (the qaccel__plearn__* names of qaccel.report.metrics: exact = the 3-stage
design's lag 0 run, lagged = the 5-stage design's lag 5 run; the classic learner's under the flow's
qaccel__learn__* names) and the three synthesis folders. A report, not a test.
"""

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gateware.learn.pipelined import stages_for
from qaccel.flow.learn import synthesize_learner
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map
from qaccel.report.metrics import write_metrics
from qaccel.runs.learning import first_learn_difference, learn_on
from sw.model import run

RUNS = (("classic", 0), ("pipelined", 0), ("pipelined", 3), ("pipelined", 5))


def success(grid, q, episodes=10_000):
    """The slippery success rate of the greedy policy of the integer table ``q``."""
    return float(np.mean([r.reward for r in run(grid, q.astype(float), episodes, 100, seed=12345, slippery=True)]))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=10_000)
    p.add_argument("--backend", default="verilator")
    p.add_argument("--out", default="build/bench_learners")
    args = p.parse_args(argv)
    out = Path(args.out)
    grid = load_map("thesis4x4")
    base = LearnConfig.make(args.episodes, 100, slippery=True, seed=1)
    synth = {}
    for learner, lag in (("classic", 0), ("pipelined", 0), ("pipelined", 5)):
        rep = synthesize_learner(grid, replace(base, lag=lag), out / f"synth_{learner}{lag or ''}", learner=learner)
        synth[learner, stages_for(lag) if learner == "pipelined" else 0] = (rep.timing.fmax_mhz, rep.asic.total_um2)
    rows = []
    for learner, lag in RUNS:
        cfg = replace(base, lag=lag)
        t0 = time.perf_counter()
        got, cycles = learn_on(args.backend, grid, cfg, learner=learner)
        seconds = time.perf_counter() - t0
        want, _ = learn_on("model", grid, cfg)
        diff = first_learn_difference(got, want)
        fmax, area = synth[learner, stages_for(lag) if learner == "pipelined" else 0]
        upc = got.steps / cycles
        rows.append({"learner": learner, "lag": lag, "equal": diff is None, "steps": got.steps, "cycles": cycles,
                     "upc": upc, "fmax": fmax, "area": area, "ups": upc * fmax * 1e6,
                     "success": success(grid, got.q), "seconds": seconds})
    ref = rows[0]
    print(f"thesis4x4 slippery, {args.episodes} episodes, {args.backend} backend; OSU018 typical, no wires")
    print(f"{'learner':<10} {'lag':>3} {'model':>6} {'updates':>9} {'cycles':>9} {'upd/cyc':>8} {'Fmax MHz':>9} "
          f"{'area mm2':>9} {'M upd/s':>8} {'(ratio)':>8} {'success':>8}")
    for r in rows:
        print(f"{r['learner']:<10} {r['lag']:>3} {'equal' if r['equal'] else 'DIFF':>6} {r['steps']:>9,} "
              f"{r['cycles']:>9,} {r['upc']:>8.4f} {r['fmax']:>9.1f} {r['area'] * 1e-6:>9.4f} {r['ups'] * 1e-6:>8.1f} "
              f"{r['ups'] / ref['ups']:>8.2f} {r['success']:>8.4f}")
    classic, exact, _lag3, lagged = rows
    write_metrics(out / "metrics.json", {
        "qaccel__learn__updates_per_cycle": classic["upc"], "qaccel__learn__fmax__mhz": classic["fmax"],
        "qaccel__learn__updates_per_second": classic["ups"], "qaccel__learn__instance__area": classic["area"],
        "qaccel__plearn__fmax__mhz": exact["fmax"], "qaccel__plearn__instance__area": exact["area"],
        "qaccel__plearn__exact__updates_per_cycle": exact["upc"],
        "qaccel__plearn__exact__updates_per_second": exact["ups"],
        "qaccel__plearn__lagged__fmax__mhz": lagged["fmax"], "qaccel__plearn__lagged__instance__area": lagged["area"],
        "qaccel__plearn__lagged__updates_per_cycle": lagged["upc"],
        "qaccel__plearn__lagged__updates_per_second": lagged["ups"],
        "qaccel__plearn__exact__policy_success": exact["success"],
        "qaccel__plearn__lagged__policy_success": lagged["success"],
        "qaccel__plearn__equal_to_model": all(r["equal"] for r in rows),
    })
    print(f"wrote {out / 'metrics.json'}")
    return 0 if all(r["equal"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
