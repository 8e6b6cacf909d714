"""Learning a maze with exploring starts: the fixed-point model and the Verilator learner against a plain
tabular Q-learning loop in Python, in one run.

The map is the Moving AI ``maze-32-32-2`` (the project's ``maps/movingai/``), its goal the free cell
farthest from the first free one (row 28, column 28; 140 steps away), every episode from a free cell
(``--starts random``). All rows learn Q-learning with the same settings: ``--episodes`` (default
10,000), alpha 1.0 (the moves are deterministic), gamma 0.99, a constant epsilon 0.3, the warehouse
rewards (-1 a step and a blocked move, -20 an O, +100 the goal), the step limit rows * cols:

(a) a plain loop in Python as a tutorial writes it: a list of lists for the table, one step at a time,
    ``random.random()`` for epsilon and the start, the move and its reward computed in place
    (float; the baseline);
(b) the fixed-point model ``sw.learn.learn`` (docs/spec.md sections 9 and 11, 16-bit Q);
(c) the float trainer ``sw.train`` (numba), for scale;
(d) the learner gateware compiled by Verilator (``qaccel.runs.learning.learn_on("verilator", ...)``),
    checked equal to (b); its wall time includes the simulator's build unless cached. Skipped, with a
    note, while the backend refuses walls or exploring starts (exit 2 on the command line).

Prints steps per second of each and the ratio against (a), and the fraction of optimal starts
(docs/spec.md section 11.4, ``sw.paths``) each table reaches. Usage::

    python bench/learn_maze.py [--episodes N] [--seed S] [--maps DIR] [--no-verilator]

A benchmark, not a test: it asserts nothing but the learner's equality with the model.
"""

import argparse
import random
import time
from pathlib import Path

import numpy as np

from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig
from qaccel.maps import MapOptions, load_map
from qaccel.rewards import WAREHOUSE
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.tiles import Tile
from sw.learn import learn
from sw.paths import plan
from sw.train import TrainConfig, train

ROOT = Path(__file__).resolve().parents[1]
MAP, GOAL = "movingai/maze-32-32-2.map", (28, 28)
ALPHA, GAMMA, EPSILON = 1.0, 0.99, 0.3


def plain_loop(grid, episodes, max_steps, seed):
    """Tabular Q-learning the way a tutorial writes it: ``(q, steps, seconds)``."""
    rows, cols = grid.rows, grid.cols
    tiles = grid.tiles.tolist()
    moves = [(0, -1), (0, 1), (-1, 0), (1, 0)]  # left, right, up, down: docs/spec.md section 3
    free = [(a, b) for a in range(rows) for b in range(cols) if tiles[a][b] in (Tile.S, Tile.T)]
    q = [[0.0] * 4 for _ in range(rows * cols)]
    rng = random.Random(seed)
    steps = 0
    t0 = time.perf_counter()
    for _ in range(episodes):
        a, b = free[int(rng.random() * len(free))]
        for _ in range(max_steps):
            s = a * cols + b
            if rng.random() < EPSILON:
                action = int(rng.random() * 4)
            else:
                action = q[s].index(max(q[s]))
            da, db = moves[action]
            na, nb = a + da, b + db
            if 0 <= na < rows and 0 <= nb < cols and tiles[na][nb] != Tile.W:
                a, b = na, nb
                tile = tiles[a][b]
                reward = WAREHOUSE.goal if tile == Tile.E else WAREHOUSE.obstacle if tile == Tile.O else WAREHOUSE.step
            else:
                tile, reward = Tile.T, WAREHOUSE.wall  # blocked: the agent stays
            done = tile in (Tile.E, Tile.O)
            target = reward if done else reward + GAMMA * max(q[a * cols + b])
            q[s][action] += ALPHA * (target - q[s][action])
            steps += 1
            if done:
                break
    return np.array(q), steps, time.perf_counter() - t0


def model_config(grid, episodes, seed):
    return LearnConfig.make(episodes, grid.rows * grid.cols, alpha=ALPHA, gamma=GAMMA, epsilon_start=EPSILON,
                            epsilon_decay=1.0, epsilon_min=EPSILON, rewards="warehouse", seed=seed,
                            starts="random", grid=grid)


def verilator_row(grid, cfg, model):
    """(steps, seconds, cycles, note) of the Verilator learner, or a note why it did not run."""
    t0 = time.perf_counter()
    try:
        hw, cycles = learn_on("verilator", grid, cfg)
    except UserError as err:
        return None, None, None, f"skipped: {err}"
    seconds = time.perf_counter() - t0
    diff = first_learn_difference(hw, model)
    if diff:
        raise SystemExit(f"the Verilator learner disagrees with the model: {diff}")
    return hw.steps, seconds, cycles, f"equal to (b); {cycles:,} cycles, {cycles / hw.steps:.2f} cycles a step"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=10000)
    p.add_argument("--seed", type=int, default=1, help="seed of every run (default 1)")
    p.add_argument("--maps", type=Path, default=ROOT / "maps", help="the folder of the Moving AI maps")
    p.add_argument("--no-verilator", action="store_true", help="leave out row (d)")
    args = p.parse_args(argv)
    grid = load_map(str(args.maps / MAP), opts=MapOptions(goals=(GOAL,), random_starts=True))
    limit = grid.rows * grid.cols

    q_a, steps_a, sec_a = plain_loop(grid, args.episodes, limit, args.seed)
    cfg = model_config(grid, args.episodes, args.seed)
    t0 = time.perf_counter()
    model = learn(grid, cfg)
    sec_b = time.perf_counter() - t0
    train(grid, TrainConfig(episodes=1, starts="random"))  # numba's compilation, outside the timing
    tcfg = TrainConfig(episodes=args.episodes, alpha=ALPHA, gamma=GAMMA, epsilon=EPSILON, epsilon_decay=1.0,
                       epsilon_min=EPSILON, max_steps=limit, rewards=WAREHOUSE, starts="random", seed=args.seed)
    res_c = train(grid, tcfg)
    rows = [("(a) plain Python loop (float)", steps_a, sec_a, plan(grid, q_a).optimal_fraction, ""),
            ("(b) fixed-point model sw.learn", model.steps, sec_b, plan(grid, model.q).optimal_fraction, ""),
            ("(c) float trainer sw.train", res_c.steps, res_c.seconds, plan(grid, res_c.q).optimal_fraction, "")]
    if not args.no_verilator:
        steps_d, sec_d, _, note = verilator_row(grid, cfg, model)
        rows.append(("(d) Verilator learner", steps_d, sec_d, plan(grid, model.q).optimal_fraction
                     if steps_d else None, note))

    print(f"== {grid.name}: {grid.rows}x{grid.cols}, {len(grid.free_cells())} free cells, goal {GOAL}; "
          f"{args.episodes:,} episodes from random free cells, alpha {ALPHA}, gamma {GAMMA}, epsilon {EPSILON}, "
          f"warehouse rewards, step limit {limit}, seed {args.seed} ==")
    print(f"{'':34}{'seconds':>10}{'steps':>12}{'steps/s':>14}{'vs (a)':>9}{'optimal':>10}")
    base = steps_a / sec_a
    for name, steps, sec, frac, note in rows:
        if steps is None:
            print(f"{name:34}  {note}")
            continue
        print(f"{name:34}{sec:10.2f}{steps:12,}{steps / sec:14,.0f}{(steps / sec) / base:8.1f}x{frac:10.2%}"
              + (f"  {note}" if note else ""))
    print("optimal: the fraction of free cells whose greedy path reaches the goal in the breadth-first "
          "shortest length (docs/spec.md section 11.4)")


if __name__ == "__main__":
    main()
