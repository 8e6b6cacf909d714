"""``qaccel learn``: on-chip Q-learning or SARSA in fixed point (docs/spec.md section 9).

The run's reals (alpha, gamma, the epsilon schedule, the rewards) become the
integers of a :class:`qaccel.learnconfig.LearnConfig`, which checks them;
this module only says which flag set which field (:data:`FLAGS`). A hardware
backend is compared with the fixed-point model and exits 1 naming the first
difference. ``--qtable-init`` starts a new run from a table: the epsilon
schedule restarts at ``--epsilon-start`` and the PRNG at ``--seed``, so
learning N1 episodes and then N2 from the result is not the same as one run
of N1 + N2 episodes (it is, in a greedy deterministic run, where neither
the threshold nor the PRNG matters).
"""

import json
import sys

from ..errors import FieldError, UserError
from ..prng import agent_seed
from qaccel.backends.learners import LEARNERS
from qaccel.backends.registry import names
from ..qtable import read_npy
from ..learnconfig import ALGOS, TIES
from ..rewards import PRESETS
from ..tools import quiet
from .common import (add_ecc, add_map, add_quiet, check_writable, float_arg, get_map, int_arg, learning_warnings,
                     outputs, rewards_from, write_outputs)

#: The name of each ``--algo`` in titles and summaries.
ALGO_NAMES = {"q": "Q-learning", "sarsa": "SARSA", "double": "double Q-learning"}

HELP = "learn a Q-table on the accelerator (fixed-point Q-learning or SARSA; model or hardware backend)"

#: Contract field (of LearnConfig.make, LearnConfig and Rewards) -> the flag that sets it.
FLAGS = {
    "algo": "--algo", "episodes": "--episodes", "max_steps": "--max-steps", "n_actions": "--actions",
    "alpha": "--alpha", "alpha_q": "--alpha", "gamma": "--gamma", "gamma_q": "--gamma",
    "epsilon_start": "--epsilon-start", "eps0": "--epsilon-start",
    "epsilon_min": "--epsilon-min", "eps_min": "--epsilon-min",
    "epsilon_decay": "--epsilon-decay", "decay_q": "--epsilon-decay",
    "rewards": "--rewards", "rewards.step": "--reward-step", "r_step": "--reward-step",
    "rewards.obstacle": "--reward-obstacle", "r_obstacle": "--reward-obstacle",
    "rewards.goal": "--reward-goal", "r_goal": "--reward-goal",
    "rewards.wall": "--reward-wall", "r_wall": "--reward-wall",
    "q_bits": "--q-bits", "q_frac": "--q-frac", "seed": "--seed", "slippery": "--slippery",
    "episode_bits": "--episode-bits", "step_bits": "--step-bits", "ecc": "--ecc", "lag": "--lag",
}

REWARD_FLAGS = {"step": "reward_step", "obstacle": "reward_obstacle", "goal": "reward_goal", "wall": "reward_wall"}


def add_arguments(p):
    add_map(p, starts=True)
    p.add_argument("--episodes", metavar="N", type=int_arg, required=True, help="episodes to learn")
    p.add_argument("--max-steps", metavar="L", type=int_arg, default=None,
                   help="step limit per episode (default 100 up to 16 states, 200 up to 64, else 4*rows*cols)")
    p.add_argument("--algo", choices=ALGOS, default="q",
                   help="q (Q-learning, default), sarsa or double (double Q-learning, two tables, docs/spec.md 9.10)")
    p.add_argument("--alpha", metavar="A", type=float_arg, default=None, help="learning rate, 0 < alpha <= 1 (default 0.1)")
    p.add_argument("--gamma", metavar="G", type=float_arg, default=None, help="discount, 0 <= gamma <= 1 (default 0.99)")
    p.add_argument("--epsilon-start", metavar="P", type=float_arg, default=None,
                   help="exploration probability of episode 0 (default 1.0)")
    p.add_argument("--epsilon-decay", metavar="D", type=float_arg, default=None,
                   help="epsilon multiplier after each episode, 0 < d <= 1 (default 0.995)")
    p.add_argument("--epsilon-min", metavar="P", type=float_arg, default=None, help="epsilon floor (default 0.01)")
    p.add_argument("--rewards", choices=tuple(PRESETS), default="thesis",
                   help="reward preset: thesis (0/0/1), warehouse (-1/-20/100), indoor (-1/-5/1000)")
    p.add_argument("--reward-step", metavar="X", type=float_arg, help="reward for landing on S/T (overrides the preset)")
    p.add_argument("--reward-obstacle", metavar="X", type=float_arg, help="reward for landing on O (overrides the preset)")
    p.add_argument("--reward-goal", metavar="X", type=float_arg, help="reward for landing on E (overrides the preset)")
    p.add_argument("--reward-wall", metavar="X", type=float_arg,
                   help="reward for a blocked move, into a wall or off the grid (default: the preset's, which is "
                        "the step reward but for indoor; docs/spec.md section 11.1)")
    p.add_argument("--ties", choices=TIES, default="lowest",
                   help="a greedy tie: lowest (the lowest action code, default) or random (drawn from the PRNG, "
                        "docs/spec.md section 11.3)")
    p.add_argument("--q-bits", metavar="W", type=int_arg, default=16, help="width of a Q value, 2..32 (default 16)")
    p.add_argument("--q-frac", metavar="F", type=int_arg, default=None,
                   help="fraction bits of a Q value, below W (default: the largest F with the rewards "
                        "within a quarter of the range)")
    p.add_argument("--qtable-init", metavar="Q.npy",
                   help="start from this float table (rows*cols x actions) instead of zeros: a new run from it")
    p.add_argument("--slippery", action="store_true", help="FrozenLake-style 1/3 slip (docs/spec.md section 7)")
    p.add_argument("--seed", metavar="S", type=int_arg, default=1, help="xorshift32 seed, non-zero 32-bit (default 1)")
    p.add_argument("--actions", type=int_arg, choices=(4, 8), default=None,
                   help="action set: 4 or 8 (default 4, or the columns of --qtable-init)")
    p.add_argument("--episode-bits", type=int_arg, help="episode counter width (default: 8, or wider to fit)")
    p.add_argument("--step-bits", type=int_arg, help="step counter width (default: 8, or wider to fit)")
    p.add_argument("--backend", choices=names("learn"), default="model", help="default: model")
    p.add_argument("--agents", type=int_arg, default=1,
                   help="learners: 1 (QLearner, default) or 8 independent learners interleaved over one "
                        "pipelined datapath, each seeded from --seed (docs/spec.md section 9.7; backends "
                        "model, amaranth, iverilog, verilator)")
    p.add_argument("--runs", metavar="N", type=int_arg, default=None,
                   help="with --agents 8: a job of N runs, 8..255 (default 8); run j is seeded from --seed "
                        "and j, and a learner whose run is over takes the next waiting run (docs/spec.md "
                        "section 9.7)")
    p.add_argument("--learner", choices=LEARNERS, default=None,
                   help="the single learner on a hardware backend: pipelined (its tables in block RAM, "
                        "docs/spec.md 9.9) or classic (9.6); default: the pipelined one wherever it runs the "
                        "run, else the classic one (--ecc, --algo double)")
    p.add_argument("--single-port", action="store_true",
                   help="with --learner pipelined on amaranth, iverilog, verilator or gate: its single-port form "
                        "(docs/spec.md 9.9; the Q table as in iCE40 SPRAM, no step in the cycle after a write): the "
                        "same run, more cycles")
    p.add_argument("--lag", metavar="D", type=int_arg, default=0,
                   help="updates that lag D steps (docs/spec.md 9.8): 0 (exact, default); the model runs any D, "
                        "--learner pipelined 0, 3 or 5 (the depth of its update pipeline)")
    add_ecc(p)
    p.add_argument("--netlist", metavar="FILE",
                   help="gate backend: the learner's flat OSU018 netlist (asic_flat.v of `qaccel synth --learn` "
                        "or the flow's synth_learn/, built for this map size, --q-bits, --actions and counter "
                        "widths); default: synthesise one first (minutes)")
    p.add_argument("--json", action="store_true",
                   help='print {"episodes", "q", "policy", "saturated", "cycles", "backend"}')
    p.add_argument("-o", "--out", metavar="Q.npy",
                   help="write the learned table as floats q / 2^F, its learning curve as Q.curve.png and its "
                        "policy map as Q.policy.png")
    p.add_argument("--no-check", action="store_true", help="do not compare a hardware backend with the model")
    p.add_argument("--rows", type=int_arg, default=20, help="table rows to print without --json (default: 20)")
    add_quiet(p)


def load_init(path):
    """The raw array of ``--qtable-init`` (checked for shape and values later, when W and F are known)."""
    return read_npy(path, "--qtable-init", f"--qtable-init {path}")


def make_config(args, grid, init=None):
    """The checked :class:`~qaccel.learnconfig.LearnConfig` of the parsed options."""
    from ..learnconfig import LearnConfig

    n_actions = args.actions
    if n_actions is None:
        n_actions = init.shape[1] if init is not None and init.ndim == 2 and init.shape[1] in (4, 8) else 4
    given = {"alpha": args.alpha, "gamma": args.gamma, "epsilon_start": args.epsilon_start,
             "epsilon_decay": args.epsilon_decay, "epsilon_min": args.epsilon_min}
    rewards = rewards_from(args)
    try:
        return LearnConfig.make(args.episodes, args.max_steps, algo=args.algo, rewards=rewards,
                                q_bits=args.q_bits, q_frac=args.q_frac, seed=args.seed, slippery=args.slippery,
                                n_actions=n_actions, episode_bits=args.episode_bits, step_bits=args.step_bits,
                                grid=grid, ecc=args.ecc, starts=getattr(args, "starts", "fixed"),
                                ties=getattr(args, "ties", "lowest"), lag=getattr(args, "lag", 0),
                                **{k: v for k, v in given.items() if v is not None})
    except FieldError as err:
        name = err.field.partition(".")[2]
        if err.field.startswith("rewards.") and getattr(args, REWARD_FLAGS[name], None) is None:
            # The value came from the preset, not from --reward-NAME: name the flag the user typed.
            raise UserError(f"--rewards {args.rewards}: its {name} reward {err.value} does not fit: "
                            f"expected {err.expected}") from None
        raise


def config_and_table(args, grid):
    """The checked LearnConfig of the parsed options and the quantised ``--qtable-init`` (or None)."""
    from ..learnconfig import quantise_table

    init = load_init(args.qtable_init) if args.qtable_init else None
    cfg = make_config(args, grid, init)
    if init is None:
        return cfg, None
    return cfg, quantise_table(init, cfg.q_bits, cfg.q_frac, where=f"--qtable-init {args.qtable_init}",
                               shape=(grid.n_states, cfg.n_actions))


def run_title(args, grid, cfg):
    """The title of a run's pictures."""
    return (f"{ALGO_NAMES[cfg.algo]} on {grid.name}, "
            f"{'slippery' if cfg.slippery else 'deterministic'}, W={cfg.q_bits} F={cfg.q_frac}, {args.backend}")


def learn_outputs(args):
    """The ``-o`` files (npy, curve, policy), checked writable before the run; None without ``-o``."""
    if not args.out:
        return None
    paths = outputs(args.out)
    out = {"npy": paths["npy"], "curve": paths["curve"], "policy": paths["policy"]}
    check_writable(list(out.values()))
    return out


def run(args):
    from qaccel.runs.job import learn_job

    grid = get_map(args)
    if args.rows < 0:
        raise UserError(f"--rows {args.rows}: expected 0 or more")
    cfg, q_init = config_and_table(args, grid)
    out = learn_outputs(args)
    with quiet(args.quiet):
        job = learn_job(args.backend, grid, cfg, q_init, agents=args.agents, netlist=args.netlist, runs=args.runs,
                        check=not args.no_check, learner=args.learner,
                        single_port=getattr(args, "single_port", False))
    if job.difference:
        print(f"qaccel learn: MISMATCH with the reference model: {job.difference}", file=sys.stderr)
    (print_one if job.agents == 1 else print_agents)(args, grid, cfg, job, out)
    return 1 if job.difference else 0


def print_one(args, grid, cfg, job, out):
    """The one learner's ``-o`` files, its warning, and (unless ``--quiet``) its JSON or table and summary."""
    import numpy as np

    from qaccel.runs.learning import as_json
    from qaccel.report.table import format_records

    result, cycles = job.result, job.cycles
    if out:
        learned = np.asarray(result.q, dtype=np.float64) / 2.0 ** cfg.q_frac
        write_outputs(args, out, grid, learned, result.records, run_title(args, grid, cfg))
    if result.saturated:
        print(f"qaccel learn: warning: updates clamped at the {cfg.q_bits}-bit range "
              f"({cfg.q_bits} bits, {cfg.q_frac} fraction bits); the table is distorted: "
              f"give more --q-bits or a smaller --q-frac", file=sys.stderr)
    for line in learning_warnings(grid, result.q, result.records, cfg.starts):
        print(f"qaccel learn: warning: {line}", file=sys.stderr)
    if args.quiet:
        return
    if args.json:
        obj = as_json(result, cycles, args.backend)
        if job.learner not in (None, "classic") or cfg.lag:       # docs/spec.md 9.9
            obj.update(learner=job.learner, lag=cfg.lag)
        if getattr(args, "single_port", False):
            obj["single_port"] = True
        if cfg.algo == "double":                        # docs/spec.md 9.10: the two tables beside the mean
            obj.update(q_a=[[int(v) for v in row] for row in result.q_a],
                       q_b=[[int(v) for v in row] for row in result.q_b])
        print(json.dumps(obj))
        return
    print(format_records(result.records, args.rows))
    n = len(result.records)
    wins = sum(r.reward for r in result.records)
    print(f"{ALGO_NAMES[cfg.algo]} ({cfg.q_bits}-bit Q, {cfg.q_frac} fraction bits): "
          f"success rate {wins / n:.4f} ({wins}/{n}), saturated: {str(bool(result.saturated)).lower()}, "
          f"{result.updates} updates in {result.steps} steps")
    if cycles is not None:
        form = " (single-port)" if getattr(args, "single_port", False) else ""
        print(f"{cycles} clock cycles ({args.backend} backend, {job.learner} learner{form}, lag {cfg.lag}): "
              f"{result.steps / cycles:.4f} updates per cycle")
    if result.ecc is not None:
        e = result.ecc
        print(f"ECC ({e['mode']}): {e['corrected']} corrected, {e['detected']} uncorrectable uses; "
              f"error flag {e['error']}")
    if job.checked and not job.difference:
        print("records, Q-table, policy and saturation equal the reference model")
    if out:
        print(f"wrote {out['npy']}, {out['curve']}, {out['policy']}")


def print_agents(args, grid, cfg, job, out):
    """``--agents 8``: the job's ``-o`` files (docs/spec.md section 9.7), its warning, and (unless
    ``--quiet``) its JSON or one line per run."""
    import numpy as np

    from qaccel.runs.eight import agents_json, updates_per_cycle

    results, cycles = job.results, job.cycles
    if out:
        tables = np.stack([np.asarray(r.q, dtype=np.float64) / 2.0 ** cfg.q_frac for r in results])
        agents_npy = out["npy"].with_name(out["npy"].stem + ".agents.npy")
        write_outputs(args, out, grid, tables[0], results[0].records,
                      run_title(args, grid, cfg) + f", run 0 of {len(results)}", {agents_npy: tables})
    clamped = [k for k, r in enumerate(results) if r.saturated]
    if clamped:
        print(f"qaccel learn: warning: updates of run(s) {', '.join(map(str, clamped))} clamped at the "
              f"{cfg.q_bits}-bit range ({cfg.q_frac} fraction bits); those tables are distorted: give more "
              f"--q-bits or a smaller --q-frac", file=sys.stderr)
    warn_runs(grid, cfg, results)
    if args.quiet:
        return
    if args.json:
        print(json.dumps(agents_json(results, cycles, args.backend)))
        return
    for k, r in enumerate(results):
        n, wins = len(r.records), sum(x.reward for x in r.records)
        print(f"run {k} (seed {agent_seed(cfg.seed, k)}): success rate {wins / n:.4f} ({wins}/{n}), "
              f"{r.steps} updates, saturated: {str(bool(r.saturated)).lower()}")
    if cycles is not None:
        print(f"{cycles} clock cycles ({args.backend} backend): {updates_per_cycle(results, cycles):.5f} "
              f"updates per cycle")
    if job.checked and not job.difference:
        print(f"records and Q-tables of all {len(results)} runs equal the reference model")
    if out:
        print(f"wrote {out['npy']} (run 0), {agents_npy} (all), {out['curve']}, {out['policy']}")


def warn_runs(grid, cfg, results):
    """``--agents 8``: the docs/spec.md section 11.7 warnings of the job's runs on stderr, one line per
    kind (no goal reached, a greedy path that fails): the first run's words and the other runs' numbers."""
    kinds = {}
    for k, r in enumerate(results):
        for line in learning_warnings(grid, r.q, r.records, cfg.starts):
            kinds.setdefault(line.startswith("no episode"), []).append((k, line))
    for items in kinds.values():
        (first, line), others = items[0], [str(k) for k, _ in items[1:]]
        also = f"; also in run(s) {', '.join(others)}" if others else ""
        print(f"qaccel learn: warning: run {first}: {line}{also}", file=sys.stderr)
