"""``qaccel train``: learn a Q-table for a map; write Q.npy, Q.log.json, Q.curve.png, Q.path.png and
Q.policy.png (the table's policy map, :mod:`qaccel.pictures.policy_map`)."""

import sys

from ..errors import UserError
from ..rewards import PRESETS
from qaccel.thesis import ALPHA, EPSILON0, EPSILON_DECAY, EPSILON_MIN, GAMMA
from .common import (add_map, add_quiet, check_writable, float_arg, get_map, int_arg, learning_warnings, outputs,
                     rewards_from)

HELP = "train a Q-table on a map (Q-learning, SARSA or Double Q-learning)"

#: The flag that sets each sw.train.TrainConfig field whose flag is not ``--field-name``
#: (qaccel.cli re-words a FieldError with it).
FLAGS = {"epsilon": "--epsilon-start", "n_actions": "--actions", "rewards.step": "--reward-step",
         "rewards.obstacle": "--reward-obstacle", "rewards.goal": "--reward-goal", "rewards.wall": "--reward-wall"}


def _trainer():
    """:mod:`sw.train`, imported on first use, not with this module: it imports numba and Gymnasium
    (about 0.4 s) and ``qaccel --help`` imports every command module."""
    import sw.train
    return sw.train


def add_arguments(p):
    add_map(p, starts=True)
    p.add_argument("-o", "--out", required=True, metavar="Q.npy",
                   help="output Q-table (.npy); the log and plots are written next to it")
    p.add_argument("--episodes", metavar="N", type=int_arg, default=10000, help="training episodes (default 10000)")
    p.add_argument("--seed", metavar="S", type=int_arg, default=0, help="seed of the training run, 0..2**32-1 (default 0)")
    p.add_argument("--slippery", action="store_true", help="FrozenLake-style 1/3 slip (docs/spec.md section 7)")
    p.add_argument("--algo", choices=("q", "sarsa", "double"), default="q",
                   help="q (Q-learning, default), sarsa, or double (Double Q-learning)")
    p.add_argument("--alpha", metavar="A", type=float_arg, default=None, help=f"learning rate, 0 < alpha <= 1 (default {ALPHA})")
    p.add_argument("--gamma", metavar="G", type=float_arg, default=None, help=f"discount, 0 <= gamma <= 1 (default {GAMMA})")
    p.add_argument("--epsilon-start", metavar="E", type=float_arg, default=None, help=f"initial epsilon (default {EPSILON0})")
    p.add_argument("--epsilon-decay", metavar="D", type=float_arg, default=None,
                   help=f"epsilon multiplier per episode, 0 < d <= 1 (default {EPSILON_DECAY})")
    p.add_argument("--epsilon-min", metavar="E", type=float_arg, default=None, help=f"epsilon floor (default {EPSILON_MIN})")
    p.add_argument("--max-steps", metavar="L", type=int_arg, default=None,
                   help="step limit per episode (default 100 up to 16 states, 200 up to 64, else 4*rows*cols)")
    p.add_argument("--actions", type=int_arg, choices=(4, 8), default=4, help="action set: 4 or 8 (default 4)")
    p.add_argument("--rewards", choices=tuple(PRESETS), default="thesis",
                   help="reward preset (step/obstacle/goal): " + ", ".join(
                       f"{name} ({r.step:g}/{r.obstacle:g}/{r.goal:g})" for name, r in PRESETS.items()))
    p.add_argument("--reward-step", metavar="X", type=float_arg, help="reward per step on S/T (overrides the preset)")
    p.add_argument("--reward-obstacle", metavar="X", type=float_arg, help="reward for landing on O (overrides the preset)")
    p.add_argument("--reward-goal", metavar="X", type=float_arg, help="reward for landing on E (overrides the preset)")
    p.add_argument("--reward-wall", metavar="X", type=float_arg,
                   help="reward for a blocked move, into a wall or off the grid (default: the preset's, which is "
                        "the step reward but for indoor; docs/spec.md section 11.1)")
    p.add_argument("--no-plots", action="store_true",
                   help="do not write the .curve.png, .path.png and .policy.png pictures")
    add_quiet(p, "print nothing on success, no progress bar")


def make_config(args):
    """The :class:`sw.train.TrainConfig` of the parsed options. The config checks its fields (a
    :class:`~qaccel.errors.FieldError`, which qaccel.cli words for the flag with :data:`FLAGS`)."""
    rewards = rewards_from(args)
    given = {"alpha": args.alpha, "gamma": args.gamma, "epsilon": args.epsilon_start,
             "epsilon_decay": args.epsilon_decay, "epsilon_min": args.epsilon_min}
    return _trainer().TrainConfig(algo=args.algo, episodes=args.episodes, max_steps=args.max_steps,
                                  slippery=args.slippery, n_actions=args.actions, rewards=rewards,
                                  seed=args.seed, starts=args.starts,
                                  **{k: v for k, v in given.items() if v is not None})


def run(args):
    grid = get_map(args)
    cfg = make_config(args)
    out = outputs(args.out)
    check_writable(list(out.values()) if not args.no_plots else [out["npy"], out["log"]])

    trainer = _trainer()
    result = trainer.train(grid, cfg, progress=not args.quiet and sys.stderr.isatty())
    try:
        log = trainer.save_run(grid, result, out["npy"], plots=not args.no_plots)
    except UserError as err:
        raise UserError(f"-o: {err}") from None
    cfg = result.config
    if not args.no_plots:
        from ..pictures.policy_map import policy_map
        try:
            policy_map(grid, result.q, out["policy"],
                       f"{cfg.algo} on {grid.name} ({'slippery' if cfg.slippery else 'deterministic'}), "
                       f"{cfg.episodes} episodes: greedy policy")
        except OSError as err:
            raise UserError(f"-o: cannot write {out['policy']}: {err.strerror or err}") from None
    record = log["greedy_rollout"]
    for line in learning_warnings(grid, result.q, starts=cfg.starts):
        print(f"qaccel train: warning: {line}", file=sys.stderr)

    if not args.quiet:
        print("***** Average reward per thousand episodes *****")
        for count, mean in result.avg_reward_per_1000[-20:]:
            print(f"{count:>9} : {mean:.3f}")
        if len(result.avg_reward_per_1000) > 20:
            print(f"(last 20 of {len(result.avg_reward_per_1000)} blocks; all in {out['log']})")
        print(f"{cfg.algo} on {grid.name} ({'slippery' if cfg.slippery else 'deterministic'}, "
              f"{cfg.n_actions} actions): {cfg.episodes} episodes, {result.steps} steps in "
              f"{result.seconds:.2f} s")
        print(f"greedy path (no slip): last tile {record['last_tile']} after {record['steps']} steps")
        written = [out["npy"], out["log"]] + ([] if args.no_plots else [out["curve"], out["path"], out["policy"]])
        print("wrote " + ", ".join(str(p) for p in written))
    return 0
