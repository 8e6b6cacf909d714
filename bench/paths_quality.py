"""Path quality with exploring starts: the fraction of optimal starts (docs/spec.md section 11.4) after
learning, by the float trainer and by the fixed-point model, on maps with walls.

A start is *optimal* when its greedy path (``sw.paths``: argmax, lowest code on a tie, deterministic
moves) reaches ``E`` in exactly the breadth-first shortest length (``qaccel.maps.shortest_lengths``);
the fraction is taken over the free cells from which ``E`` can be reached. The maps:

- ``warehouse8x8`` (``--rewards warehouse``) and ``indoor11x11`` (``--rewards indoor``), built in;
- five 16x16 random wall maps (``qaccel.maps.random_map(16, 16, rng, obstacle=Tile.W)``, seeds 0..4);
- the Moving AI ``maze-32-32-2`` and ``random-64-64-10`` maps and the TurtleBot3 map at 0.2 m a cell
  (96 x 96), from the project's ``maps/`` folder; their goal is the free cell farthest (breadth-first)
  from the first free cell in state order, the top-left one.

Every map is learned twice with the same settings (``--starts random``): (a) the float trainer
``sw.train`` (numba; its starts drawn uniformly by its own generator) and (b) the fixed-point model
``sw.learn.learn`` (16-bit Q, F from the rewards; starts by the section 11.2 PRNG rule). The baseline of
the same script is (c) the float trainer from the map's one start (``--starts fixed``), the same
episodes: what exploring starts add. Settings: Q-learning, alpha 1.0 (the moves are deterministic),
gamma 0.99, a constant epsilon 0.3, the step limit rows * cols, the warehouse rewards (-1 a step and a
blocked move, -20 an O, +100 the goal) but on indoor11x11 (-1 / -5 / +1000). Usage::

    python bench/paths_quality.py [--quick] [--seed S] [--maps DIR] [--only NAME,...]

A benchmark, not a test: it prints and asserts nothing.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from qaccel.actions import action_set
from qaccel.learnconfig import LearnConfig
from qaccel.maps import MapOptions, load_map, movingai, random_map, ros, shortest_lengths
from qaccel.rewards import PRESETS
from qaccel.tiles import FREE, Tile
from sw.learn import learn
from sw.paths import plan
from sw.train import TrainConfig, train

ROOT = Path(__file__).resolve().parents[1]
ALPHA, GAMMA, EPSILON = 1.0, 0.99, 0.3
#: (name, map file under --maps or a built-in name, MapOptions fields, rewards preset, episodes, quick episodes)
MAPS = (
    ("warehouse8x8", "warehouse8x8", {}, "warehouse", 5000, 2000),
    ("indoor11x11", "indoor11x11", {}, "indoor", 5000, 2000),
    *((f"random16x16 seed {k}", k, {}, "warehouse", 5000, 2000) for k in range(5)),
    ("maze-32-32-2", "movingai/maze-32-32-2.map", {}, "warehouse", 10000, 3000),
    ("random-64-64-10", "movingai/random-64-64-10.map", {}, "warehouse", 30000, 5000),
    ("turtlebot3 0.2 m", "ros/turtlebot3_world.yaml", {"cell_size": 0.2}, "warehouse", 10000, 3000),
)


def farthest_goal(spec, opts):
    """The free cell farthest (breadth-first, 4 actions) from the first free cell in state order of the
    Moving AI or ROS map ``spec`` (read with ``opts``, the MapOptions fields)."""
    tiles = ros.read(spec, opts.get("cell_size")).tiles if ros.is_ros(spec) else \
        movingai.read_map(Path(spec).read_text(), spec)
    first = tuple(int(v) for v in np.argwhere(np.isin(tiles, FREE))[0])
    probe = load_map(spec, opts=MapOptions(**opts, random_starts=True, goals=(first,)))
    dist = shortest_lengths(probe, action_set(4))
    return tuple(int(v) for v in np.unravel_index(np.argmax(dist), dist.shape))


def grid_of(source, opts, maps_dir):
    """The GridMap of one :data:`MAPS` entry (None, with a note, when its file is missing)."""
    if isinstance(source, int):
        return random_map(16, 16, np.random.default_rng(source), obstacle=Tile.W)
    if "/" not in source:
        return load_map(source)
    path = maps_dir / source
    if not path.exists():
        print(f"  (skipped: {path} is missing; give --maps DIR)")
        return None
    spec = str(path)
    return load_map(spec, opts=MapOptions(**opts, random_starts=True, goals=(farthest_goal(spec, opts),)))


def float_run(grid, rewards, episodes, starts, seed):
    """(optimal fraction, steps, seconds) of the float trainer."""
    cfg = TrainConfig(episodes=episodes, alpha=ALPHA, gamma=GAMMA, epsilon=EPSILON, epsilon_decay=1.0,
                      epsilon_min=EPSILON, max_steps=grid.rows * grid.cols, rewards=PRESETS[rewards],
                      starts=starts, seed=seed)
    res = train(grid, cfg)
    return plan(grid, res.q).optimal_fraction, res.steps, res.seconds


def fixed_point_run(grid, rewards, episodes, seed):
    """(optimal fraction, steps, seconds, saturated) of the fixed-point model."""
    cfg = LearnConfig.make(episodes, grid.rows * grid.cols, alpha=ALPHA, gamma=GAMMA, epsilon_start=EPSILON,
                           epsilon_decay=1.0, epsilon_min=EPSILON, rewards=rewards, seed=seed + 1,
                           starts="random", grid=grid)
    t0 = time.perf_counter()
    res = learn(grid, cfg)
    return plan(grid, res.q).optimal_fraction, res.steps, time.perf_counter() - t0, res.saturated


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer episodes (a minute or so)")
    p.add_argument("--seed", type=int, default=0, help="training seed (the fixed-point model: seed + 1)")
    p.add_argument("--maps", type=Path, default=ROOT / "maps", help="the folder of the Moving AI and ROS maps")
    p.add_argument("--only", help="comma-separated map names (a prefix is enough)")
    args = p.parse_args(argv)
    train(load_map("thesis4x4"), TrainConfig(episodes=1))  # numba's compilation, outside the timings
    print(f"Q-learning, alpha {ALPHA}, gamma {GAMMA}, epsilon {EPSILON} constant, step limit rows*cols, "
          f"seed {args.seed}")
    print(f"{'map':20}{'size':>8}{'cells':>7}{'episodes':>9}  {'(a) float':>10}{'(b) fixed':>10}"
          f"{'(c) fixed start':>16}  {'(a) steps/s':>12}{'(b) steps/s':>12}{'(a)/(b)':>8}")
    rows = []
    for name, source, opts, rewards, episodes, quick in MAPS:
        if args.only and not any(name.startswith(k) for k in args.only.split(",")):
            continue
        grid = grid_of(source, opts, args.maps)
        if grid is None:
            continue
        n = quick if args.quick else episodes
        fa, sa, ta = float_run(grid, rewards, n, "random", args.seed)
        fb, sb, tb, sat = fixed_point_run(grid, rewards, n, args.seed)
        fc = float_run(grid, rewards, n, "fixed", args.seed)[0]
        cells = len(plan(grid, np.zeros((grid.n_states, 4))).reachable)
        rows.append((name, fa, fb))
        print(f"{name:20}{grid.rows:>4}x{grid.cols:<3}{cells:>7}{n:>9}  {fa:>10.2%}{fb:>10.2%}{fc:>16.2%}  "
              f"{sa / ta:>12,.0f}{sb / tb:>12,.0f}{(sa / ta) / (sb / tb):>7.0f}x"
              + ("  (b) saturated" if sat else ""), flush=True)
    r16 = [(fa, fb) for name, fa, fb in rows if name.startswith("random16x16")]
    if r16:
        print(f"16x16 random wall maps: (a) min {min(a for a, _ in r16):.2%}, mean {np.mean([a for a, _ in r16]):.2%}; "
              f"(b) min {min(b for _, b in r16):.2%}, mean {np.mean([b for _, b in r16]):.2%}")
    print("cells: free cells from which E can be reached (the fraction's denominator); (c) is (a) from the "
          "map's one start, the baseline")


if __name__ == "__main__":
    main()
