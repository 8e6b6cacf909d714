"""A study's sweep as one eight-learner job, against the same sweep one learning run at a time and
against the model, in one process (docs/spec.md 9.7 "Per-run settings", 12.2 ``--agents 8``).

The sweep is the README's alpha study (the indoor map ``indoor11x11``, warehouse rewards, epsilon
decay 0.99, alpha 0.1, 0.5, 0.9, 400 episodes looked at every 20, exploring starts) with ``--seeds``
seeds (default 8, as the issue asks). Timed, each row serially in this process:

(a) the one-learner Verilator learner, one run at a time: every (value, seed, checkpoint) a call of
    ``qaccel.runs.learning.learn_on("verilator", ...)`` (what ``qaccel learn --backend verilator``
    does, without the process start; the simulator is built once and cached) -- the baseline;
(b) the eight-learner top on Verilator with per-run settings: every (value, seed, checkpoint) a run
    of one job (:func:`qaccel.runs.study.run_eight_task`; a job holds at most 255 runs, so a few
    jobs, each built for its own settings: the builds are in the time);
(c) the fixed-point model as ``qaccel study`` runs it (one traced run per (value, seed)).

Prints each row's wall time, its ratio against (a), the hardware cycles of (b), and checks that the three give the same convergence for every run (so the same study JSON),
and prints the study's points. Writes ``build/bench_study_eight/result.json``. Usage::

    python bench/study_eight.py [--seeds S] [--episodes N] [--every K] [--values 0.1,0.5,0.9]

A benchmark, not a test: it asserts nothing but the equality of the three.
"""

import argparse
import json
import time
from pathlib import Path

from tqdm import tqdm

from qaccel.maps import load_map
from qaccel.runs import study as runs
from qaccel.runs.learning import learn_on
from sw.convergence import checkpoints, convergence


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--episodes", type=int, default=400)
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--values", default="0.1,0.5,0.9")
    ap.add_argument("--out", default="build/bench_study_eight")
    args = ap.parse_args()
    grid = load_map("indoor11x11")
    values = [float(v) for v in args.values.split(",")]
    learn = {"episodes": args.episodes, "rewards": "warehouse", "epsilon_decay": 0.99, "starts": "random"}
    cfgs = [runs.make_config(learn, grid=grid, alpha=v, seed=s) for v in values for s in range(1, args.seeds + 1)]
    opt, tol = 0.9, 0.05
    ks = checkpoints(args.episodes, args.every)
    n_runs = len(cfgs) * len(ks)
    print(f"sweep: alpha {values} x {args.seeds} seeds x {len(ks)} checkpoints = {n_runs} runs "
          f"({sum(k for k in ks) * len(cfgs)} episodes) on {grid.name}")

    t0 = time.perf_counter()
    model = [runs.run_task(runs.StudyTask("model", grid, c, args.every, opt, tol)) for c in tqdm(cfgs, desc="model")]
    t_model = time.perf_counter() - t0

    t0 = time.perf_counter()
    bar = tqdm(total=n_runs, desc="one learner at a time")

    def one(grid, cfg, q_init):
        bar.update(1)
        return learn_on("verilator", grid, cfg, q_init)[0]

    single = [convergence(grid, c, args.every, opt, tol, None, one) for c in cfgs]
    bar.close()
    t_single = time.perf_counter() - t0

    t0 = time.perf_counter()
    per = max(1, runs.MAX_RUNS // len(ks))
    cycles, eight = [], []
    real = runs.learn_settings_on
    for i in tqdm(range(0, len(cfgs), per), desc="eight-learner jobs"):
        runs.learn_settings_on = lambda b, g, r, **kw: real(b, g, r, cycles_out=cycles, **kw)
        try:
            eight += runs.run_eight_task(runs.EightTask("verilator", grid, tuple(cfgs[i:i + per]), args.every, opt, tol))
        finally:
            runs.learn_settings_on = real
    t_eight = time.perf_counter() - t0

    same = all(a.as_json() == b.as_json() == c.as_json() for a, b, c in zip(model, single, eight))
    print(f"\n(a) one learner at a time, Verilator: {t_single:8.1f} s  1.00x")
    print(f"(b) eight learners, {len(cycles)} job(s):       {t_eight:8.1f} s  {t_single / t_eight:5.2f}x "
          f"({sum(cycles):,} cycles)")
    print(f"(c) fixed-point model:               {t_model:8.1f} s  {t_single / t_model:5.2f}x")
    print(f"identical convergence in all three: {same}")
    n = args.seeds
    for i, v in enumerate(values):
        pts = [r.policy for r in eight[i * n:(i + 1) * n]]
        done = [p for p in pts if p is not None]
        mean = f"{sum(done) / len(done):.1f}" if done else "none"
        print(f"  alpha {v}: policy converged in {len(done)}/{n} runs, mean {mean} episodes")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "result.json").write_text(json.dumps({
        "runs": n_runs, "jobs": len(cycles), "cycles": cycles, "seconds": {"single": t_single, "eight": t_eight,
                                                                           "model": t_model},
        "speedup_eight_vs_single": t_single / t_eight, "identical": same,
        "policy": [[r.policy for r in eight[i * n:(i + 1) * n]] for i in range(len(values))]}, indent=1) + "\n")
    if not same:
        raise SystemExit("the three differ")


if __name__ == "__main__":
    main()
