"""The pipelined learner's single-port form (the iCEBreaker's SPRAM build) on the Moving AI 128 x 128
maze on Verilator, against the model and the two-port form.

maps/movingai/maze-128-128-1.map (walls: the learner's walls form), start (1, 1), goal (127, 127) --
the map `qaccel board build` builds for the iCEBreaker with its Q table in SPRAM (docs/board.md) --
learned exact and with --lag 3 by the single-port form (docs/spec.md 9.9) and by the two-port form on
the Verilator backend (the map written through the host ports into a design with empty memories),
each checked equal to the fixed-point model of its lag; prints steps, cycles, updates per cycle, and
the single-port form's cycles as a ratio of the two-port form's in the same run.

    python bench/learn_maze128.py [--episodes N] [--max-steps L]

A report, not a test (tests/gateware/test_pipelined_single_port.py checks small maps on every backend).
"""

import argparse
import time
from dataclasses import replace
from pathlib import Path

from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map
from qaccel.maps.load import MapOptions
from qaccel.runs.learning import first_learn_difference, learn_on

MAZE = Path(__file__).resolve().parents[1] / "maps" / "movingai" / "maze-128-128-1.map"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--max-steps", type=int, default=4000)
    args = p.parse_args(argv)
    grid = load_map(str(MAZE), opts=MapOptions(start=(1, 1), goals=((127, 127),)))
    base = LearnConfig.make(args.episodes, args.max_steps, grid=grid)
    print(f"{MAZE.name}: {grid.rows}x{grid.cols} ({grid.n_states:,} cells, walls {grid.has_walls}), start "
          f"{grid.start}, {args.episodes} episodes, step limit {args.max_steps}")
    ok = True
    for lag in (0, 3):
        cfg = replace(base, lag=lag)
        t0 = time.perf_counter()
        want, _ = learn_on("model", grid, cfg)
        model = time.perf_counter() - t0
        cycles = {}
        for single_port in (True, False):
            t0 = time.perf_counter()
            got, cycles[single_port] = learn_on("verilator", grid, cfg, learner="pipelined", single_port=single_port)
            hw = time.perf_counter() - t0
            diff = first_learn_difference(got, want)
            ok = ok and diff is None
            print(f"lag {lag}, {'single' if single_port else 'two'}-port: "
                  f"{'equal to the model' if diff is None else 'DIFFERS: ' + diff}; {got.steps:,} steps in "
                  f"{cycles[single_port]:,} cycles ({got.steps / cycles[single_port]:.4f} updates/cycle), "
                  f"{sum(r.reward for r in got.records)} goals reached; Verilator {hw:.1f} s (build included), "
                  f"model {model:.1f} s")
        print(f"lag {lag}: the single-port form takes {cycles[True] / cycles[False]:.3f} x the two-port form's cycles")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
