"""On-chip learning speed: the learner's updates per cycle and per second, against the
tutorial's per-step Gymnasium loop and the fixed-point software model, in one run.

All three learn slippery FrozenLake 4x4 (``thesis4x4``) with the thesis Table 3.4
hyperparameters for ``--episodes`` episodes (default 10,000):

(a) the tutorial loop (Gymnasium ``FrozenLake-v1``, one ``env.step`` and one float
    numpy update per step), wall time from the first reset to the last update;
(b) the fixed-point model ``sw.learn.learn`` (docs/spec.md section 9), wall time;
(c) the learner gateware: its generated Verilog under Icarus (``learn_iverilog``,
    checked equal to (b)) gives the clock cycles of the run; updates per cycle
    = steps / cycles, and the chip's time = cycles / Fmax, with Fmax the
    learner's OpenSTA figure from ``--synth-dir`` (a ``qaccel synth --learn``
    output folder holding report.json) or given with ``--fmax-mhz``. The
    simulator's own wall time is printed too: it is a simulation, not the chip.

Prints updates per second of each and their ratios against (a). Usage::

    python bench/learn_speed.py [--episodes N] [--fmax-mhz F | --synth-dir DIR] [--seed S]

A benchmark, not a test: it asserts nothing but the hardware's equality with the model.
"""

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from qaccel.backends.iverilog.learner import learn_iverilog
from qaccel.learnconfig import LearnConfig
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map
from qaccel.thesis import ALPHA, EPSILON0, EPSILON_DECAY, EPSILON_MIN, GAMMA
from sw.learn import learn


def tutorial_loop(episodes, seed):
    """The tutorial's float Q-learning loop on Gymnasium; (wall seconds, updates)."""
    env = gym.make("FrozenLake-v1", is_slippery=True)
    env.action_space.seed(seed)
    rng = np.random.default_rng(seed)
    q = np.zeros((env.observation_space.n, env.action_space.n))
    epsilon, updates = EPSILON0, 0
    t0 = time.perf_counter()
    env.reset(seed=seed)
    for _ in range(episodes):
        state, _ = env.reset()
        done = False
        while not done:
            action = env.action_space.sample() if rng.uniform() < epsilon else int(np.argmax(q[state]))
            nxt, reward, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            target = reward + (0.0 if terminated else GAMMA * np.max(q[nxt]))
            q[state, action] += ALPHA * (target - q[state, action])
            state = nxt
            updates += 1
        epsilon = max(EPSILON_MIN, epsilon * EPSILON_DECAY)
    return time.perf_counter() - t0, updates


def learner_fmax(args):
    if args.fmax_mhz:
        return args.fmax_mhz, "--fmax-mhz"
    rep = json.loads((Path(args.synth_dir) / "report.json").read_text())
    return float(rep["timing"]["fmax_mhz"]), f"OpenSTA, {args.synth_dir}/report.json"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=10000)
    p.add_argument("--seed", type=int, default=1, help="seed of every run (default 1)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--fmax-mhz", type=float, help="the learner's Fmax in MHz")
    g.add_argument("--synth-dir", help="a `qaccel synth --learn` output folder (report.json)")
    args = p.parse_args(argv)
    fmax, fmax_src = learner_fmax(args)
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(args.episodes, 100, slippery=True, seed=args.seed)

    wall_a, upd_a = tutorial_loop(args.episodes, args.seed)
    t0 = time.perf_counter()
    model = learn(grid, cfg)
    wall_b = time.perf_counter() - t0
    t0 = time.perf_counter()
    hw, cycles = learn_iverilog(grid, cfg)
    wall_sim = time.perf_counter() - t0
    diff = first_learn_difference(hw, model)
    if diff:
        raise SystemExit(f"the learner's Verilog disagrees with the model: {diff}")
    per_cycle = model.updates / cycles
    chip_s = cycles / (fmax * 1e6)

    rows = [("(a) tutorial Gymnasium loop (float)", wall_a, upd_a),
            ("(b) fixed-point model sw.learn", wall_b, model.updates),
            (f"(c) learner chip at {fmax:.1f} MHz", chip_s, model.updates)]
    print(f"== {args.episodes:,} slippery thesis4x4 episodes, thesis Table 3.4 hyperparameters, seed {args.seed} ==")
    print(f"{'':40}{'seconds':>12}{'updates':>12}{'updates/s':>16}{'vs (a)':>10}")
    base = upd_a / wall_a
    for name, sec, n in rows:
        print(f"{name:40}{sec:12.6f}{n:12,}{n / sec:16,.0f}{(n / sec) / base:9.0f}x")
    print(f"learner: {cycles:,} cycles for {model.updates:,} updates = {per_cycle:.4f} updates per cycle "
          f"(docs/spec.md 9.6; the rest are bubbles and the {grid.rows * grid.cols}-cycle policy write-back)")
    print(f"Fmax from {fmax_src}; (c) is cycles counted in the bit-exact Icarus simulation (equal to (b)) "
          f"divided by Fmax, not a measurement of silicon. Icarus itself took {wall_sim:.1f} s "
          f"({cycles / wall_sim:,.0f} simulated cycles/s).")


if __name__ == "__main__":
    main()
