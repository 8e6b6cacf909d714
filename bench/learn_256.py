"""The pipelined learner on a 256 x 256 map (65,536 states) on Verilator, against the model.

A random 256 x 256 map (qaccel.maps.random_map, seed 0, obstacle density 0.1, holes `O`), learned
by the pipelined learner (docs/spec.md 9.9) exact and with --lag 5 on the Verilator backend (the map
and the table written through the host ports into a design with empty memories), each checked
equal to the fixed-point model of its lag; prints steps, cycles, updates per cycle, and the wall
time of each against the model's in the same process.

    python bench/learn_256.py [--episodes N] [--max-steps L] [--side S]

A report, not a test (tests/test_pipelined_verilog.py checks 64 x 64 the same way).
"""

import argparse
import time
from dataclasses import replace

import numpy as np

from qaccel.learnconfig import LearnConfig
from qaccel.maps import random_map
from qaccel.runs.learning import first_learn_difference, learn_on


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--max-steps", type=int, default=2000)
    p.add_argument("--side", type=int, default=256)
    args = p.parse_args(argv)
    grid = random_map(args.side, args.side, np.random.default_rng(0), 0.1)
    base = LearnConfig.make(args.episodes, args.max_steps, grid=grid)
    print(f"{args.side}x{args.side} random map ({grid.n_states:,} states, start {grid.start}), "
          f"{args.episodes} episodes, step limit {args.max_steps}")
    ok = True
    for lag in (0, 5):
        cfg = replace(base, lag=lag)
        t0 = time.perf_counter()
        got, cycles = learn_on("verilator", grid, cfg, learner="pipelined")
        hw = time.perf_counter() - t0
        t0 = time.perf_counter()
        want, _ = learn_on("model", grid, cfg)
        model = time.perf_counter() - t0
        diff = first_learn_difference(got, want)
        ok = ok and diff is None
        goals = sum(r.reward for r in got.records)
        print(f"lag {lag}: {'equal to the model' if diff is None else 'DIFFERS: ' + diff}; {got.steps:,} steps in "
              f"{cycles:,} cycles ({got.steps / cycles:.4f} updates/cycle), {goals} goals reached; "
              f"Verilator {hw:.1f} s (build included), model {model:.1f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
