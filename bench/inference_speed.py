"""Running a trained policy: the tutorial Gymnasium loop, the software model, and the accelerator.

Runs the thesis Fig 3.9 greedy policy on slippery thesis4x4 for N episodes
(default 10,000) three ways in this one script and prints steps per second and
their ratios against the Gymnasium loop:

(a) the seed-style loop: Gymnasium FrozenLake-v1, one Python ``env.step`` per step;
(b) qaccel's reference model (``sw.model.run``, plain Python, the oracle);
(c) the accelerator: the same run's clock cycles (counted by the Icarus simulation of
    the generated Verilog, bit-exact with (b)) divided by the OSU018 Fmax from OpenSTA.
    (c) is a computed hardware time, not a wall-clock measurement of silicon.

    python bench/inference_speed.py [--episodes N]
"""

import argparse
import tempfile
import time

from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import RunConfig
from qaccel.backends.iverilog.inference import simulate_iverilog
from qaccel.synth import synthesize
from qaccel.thesis import FIG_3_9_GYM
from qaccel.backends.verilog import TOP, build_top
from sw.gym_ref import gymnasium_rollout
from sw.model import run as model_run


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=10000)
    args = p.parse_args(argv)
    grid, q = load_map("thesis4x4"), from_gymnasium(FIG_3_9_GYM)
    n = args.episodes

    t = time.perf_counter()
    gym_wins, gym_steps = gymnasium_rollout(q, n, seed=1)
    t_gym = time.perf_counter() - t

    t = time.perf_counter()
    recs = model_run(grid, q, n, 100, 0, 2022, True)
    t_model = time.perf_counter() - t
    steps = sum(r.steps for r in recs)

    run = RunConfig.make(n, 100, seed=2022, slippery=True)
    image = pack(grid, q)
    t = time.perf_counter()
    hw, cycles = simulate_iverilog(image, grid.start, run)
    t_icarus = time.perf_counter() - t
    assert hw == recs, "Icarus disagrees with the model"
    with tempfile.TemporaryDirectory() as tmp:
        fmax = synthesize(build_top(image, RunConfig.make(1, 1)), TOP, tmp).timing.fmax_mhz
    t_hw = cycles / (fmax * 1e6)

    print(f"\n{n:,} slippery episodes of the thesis Fig 3.9 policy on thesis4x4 ({steps:,} steps in the model run)")
    print(f"{'':38}{'seconds':>12}{'steps':>12}{'steps/s':>16}{'vs (a)':>10}")
    rows = [("(a) Gymnasium loop (seed-style)", t_gym, gym_steps), ("(b) qaccel model (Python)", t_model, steps),
            ("    generated Verilog under Icarus", t_icarus, steps),
            (f"(c) accelerator at {fmax:.1f} MHz", t_hw, steps)]
    base = gym_steps / t_gym
    for name, sec, k in rows:
        print(f"{name:38}{sec:>12.6f}{k:>12,}{k / sec:>16,.0f}{k / sec / base:>9.1f}x")
    print("(a) draws its own random slips, so its step count differs; the ratio is of steps per second.")
    print(f"success: Gymnasium {gym_wins / n:.4f}, model = hardware {sum(r.reward for r in recs) / n:.4f}; "
          f"{cycles:,} cycles (= steps + 2)")


if __name__ == "__main__":
    main()
