"""The learned quality of lagged updates (docs/spec.md section 9.8) beside exact mode.

The thesis run (thesis4x4, slippery, Table 3.4 hyperparameters, 10,000 episodes, step limit 100) is
learned by the fixed-point model with lag D = 0 (exact, section 9.2), 1, 2, 3 and 4, for several
seeds; each learned table's greedy policy is then run on the slippery map for 10,000 episodes by
the inference model (sw.model.run, PRNG seed 12345) and its success rate printed, with the ratio to
exact mode's on the same seed.

    python bench/lag_quality.py [--seeds N] [--episodes N] [--lags 0,1,2,3,4]

A report, not a test (tests/sw/test_lagged.py checks the model).
"""

import argparse

import numpy as np

from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map
from sw.lagged import learn_lagged
from sw.model import run


def success(grid, q, episodes):
    """The slippery success rate of the greedy policy of the integer table ``q``."""
    return float(np.mean([r.reward for r in run(grid, q.astype(float), episodes, 100, seed=12345, slippery=True)]))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--episodes", type=int, default=10_000)
    p.add_argument("--lags", default="0,1,2,3,4")
    args = p.parse_args(argv)
    grid = load_map("thesis4x4")
    lags = [int(d) for d in args.lags.split(",")]
    print(f"thesis4x4 slippery, {args.episodes} learning episodes, greedy success over 10,000 slippery episodes")
    print("seed  " + "  ".join(f"D={d:<2} (ratio)" for d in lags))
    table = {d: [] for d in lags}
    for seed in range(1, args.seeds + 1):
        cfg = LearnConfig.make(args.episodes, 100, slippery=True, seed=seed)
        rates = {d: success(grid, learn_lagged(grid, cfg, lag=d).q, 10_000) for d in lags}
        for d in lags:
            table[d].append(rates[d])
        base = rates[lags[0]]
        print(f"{seed:<5} " + "  ".join(f"{rates[d]:.3f} ({rates[d] / base if base else float('nan'):.3f})"
                                        for d in lags))
    print("mean  " + "  ".join(f"{np.mean(table[d]):.3f}        " for d in lags))


if __name__ == "__main__":
    main()
