"""The conveyor case's speed beside the seed thesis (docs/spec.md section 13): its Table 3 run of 200
episodes on the fixed-point model (``sw.conveyor.learn_conveyor``) and on the float reference
(``sw.conveyor_env.train_conveyor``, one ``ConveyorEnv.step`` and two numpy updates a move), wall time
each, in this one process, over ``--seeds`` seeds.

The seed's 448 s for 200 episodes is a *published figure* (its Table 3, a Pygame window at 60 frames a
second with a 2 s pause after every caught or missed part), not a baseline run here: the ratios against
it say how far a run without a window is from that experiment, not how fast Pygame is. Its appendix
code pauses ``time.sleep(2)`` in ``draw_rect`` after each of the 200 episodes that end caught or missed
(189 + 11 in Table 3), so about 400 of its 448 s are those pauses; the script prints that split too.

Usage::

    python bench/conveyor_speed.py [--episodes 200] [--seeds 5]

A benchmark, not a test: it asserts nothing.
"""

import argparse
import time

import numpy as np

from sw.conveyor import SEED_TABLE3, SEED_TABLE3_SECONDS, ConveyorConfig, learn_conveyor
from sw.conveyor_env import train_conveyor

#: The seed's pause after each caught or missed part (``draw_rect``: ``time.sleep(2)``).
SEED_PAUSE_S = 2.0


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=200, help="episodes a run (default 200, the seed's Table 3 row 4)")
    p.add_argument("--seeds", type=int, default=5, help="runs of each, seeds 1..K (default 5)")
    args = p.parse_args()

    fixed_t, float_t, fixed_steps, float_steps, fixed_s, float_s = [], [], [], [], [], []
    for seed in range(1, args.seeds + 1):
        res, dt = timed(lambda: learn_conveyor(ConveyorConfig.make(episodes=args.episodes, seed=seed)))
        fixed_t.append(dt), fixed_steps.append(res.steps), fixed_s.append(res.success()[-1])
        res, dt = timed(lambda: train_conveyor(episodes=args.episodes, seed=seed))
        float_t.append(dt), float_steps.append(res.steps), float_s.append(res.success()[-1])

    seed_s = SEED_TABLE3_SECONDS.get(args.episodes)
    print(f"conveyor 10x10, {args.episodes} episodes, {args.seeds} seeds (median wall time of a run, this process)")
    rows = (("fixed-point model (sw/conveyor.py)", fixed_t, fixed_steps, fixed_s),
            ("float reference (sw/conveyor_env.py)", float_t, float_steps, float_s))
    for name, ts, steps, succ in rows:
        med = float(np.median(ts))
        vs = f"  seed's {seed_s} s / this = {seed_s / med:,.0f}x" if seed_s else ""
        print(f"  {name:<38} {med:8.3f} s  {np.mean(steps) / med:10,.0f} moves/s  success {100 * np.mean(succ):.1f} %{vs}")
    print(f"  float reference / fixed-point model: {np.median(float_t) / np.median(fixed_t):.2f}x the time")
    if seed_s:
        row = next(r for r in SEED_TABLE3 if r[0] == args.episodes)
        paused = SEED_PAUSE_S * args.episodes
        print(f"seed thesis (published, not run here): {seed_s} s for {args.episodes} episodes, success {row[2]} %; "
              f"of it about {paused:.0f} s are its 2 s pauses after each of the {args.episodes} caught or missed "
              f"parts, leaving about {seed_s - paused:.0f} s of 60-frame/s Pygame steps")
        print(f"  against those {seed_s - paused:.0f} s: fixed point {(seed_s - paused) / np.median(fixed_t):,.0f}x, "
              f"float reference {(seed_s - paused) / np.median(float_t):,.0f}x")
    else:
        print(f"(the seed's Table 3 times are for {sorted(SEED_TABLE3_SECONDS)} episodes only)")


if __name__ == "__main__":
    main()
