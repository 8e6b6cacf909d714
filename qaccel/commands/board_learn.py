"""``qaccel board learn``: on-chip learning on a board programmed with the learner bitstream
(``qaccel board build --learn``), over the UART (docs/uart.md, "The learner bitstream").

The run's options are those of ``qaccel learn`` (the same :class:`qaccel.learnconfig.LearnConfig`,
made by :func:`qaccel.commands.learn.make_config`); the records, the Q-table and the policy
memory read back are compared with the fixed-point model (exit 1 naming the first difference).
"""

import json
import sys

import numpy as np

from gateware.link.board import BoardDesign

from ..board.driver import WINDOW, Board
from ..board.sim_port import SimSerial
from ..errors import UserError
from ..learnconfig import TIES
from qaccel.runs.learning import as_json, first_learn_difference, learn_on
from qaccel.report.table import format_records
from ..rewards import PRESETS
from .common import add_map, float_arg, get_map, int_arg
from .learn import config_and_table

#: ``--port sim``: the learner board design in the Amaranth simulator (clock, cycles per bit, time-out).
SIM_CLOCK_HZ, SIM_DIVISOR, SIM_TIMEOUT_CYCLES = 1_000_000, 4, 400


def add_port(p, design):
    """The ``--port`` option of a board command: a serial device, or 'sim' for ``design`` in the simulator."""
    p.add_argument("--port", required=True, metavar="DEVICE",
                   help=f"serial port of the board (e.g. /dev/ttyUSB1), or 'sim' for {design} in the "
                        "Amaranth simulator")


def check_link_options(args):
    """Refuse bad ``--rows``, ``--window`` and ``--timeout`` of a command that talks to a board (exit 2)."""
    if args.rows < 0:
        raise UserError(f"--rows {args.rows}: expected 0 or more")
    if not 2 <= args.window <= 0xFFFF:
        raise UserError(f"--window {args.window}: expected 2..65535")
    if not args.timeout > 0:
        raise UserError(f"--timeout {args.timeout}: expected a positive number of seconds")


def add_learn_parser(sub, parser_class):
    r = sub.add_parser("learn", help="learn a Q-table on a board programmed with the learner bitstream",
                       description="load the map (and a starting table), learn on the board, read back the Q-table "
                                   "and policy, and compare them and the records with the fixed-point model")
    add_port(r, "the learner board design")
    add_map(r, starts=True)
    r.add_argument("--episodes", metavar="N", type=int_arg, required=True, help="episodes to learn")
    r.add_argument("--max-steps", metavar="L", type=int_arg, default=None, help="step limit (default as qaccel learn)")
    r.add_argument("--algo", choices=("q", "sarsa"), default="q", help="q (Q-learning, default) or sarsa")
    for flag, what in (("--alpha", "learning rate (default 0.1)"), ("--gamma", "discount (default 0.99)"),
                       ("--epsilon-start", "exploration probability of episode 0 (default 1.0)"),
                       ("--epsilon-decay", "epsilon multiplier per episode (default 0.995)"),
                       ("--epsilon-min", "epsilon floor (default 0.01)"),
                       ("--reward-step", "reward for landing on S/T"), ("--reward-obstacle", "reward for landing on O"),
                       ("--reward-goal", "reward for landing on E"),
                       ("--reward-wall", "reward for a blocked move (the pipelined learner's walls form; default the "
                                         "step reward)")):
        r.add_argument(flag, type=float_arg, default=None, help=what)
    r.add_argument("--rewards", choices=tuple(PRESETS), default="thesis", help="reward preset (default thesis)")
    r.add_argument("--ties", choices=TIES, default="lowest",
                   help="a greedy tie: lowest (default) or random (docs/spec.md section 11.3); random on a pipelined "
                        "learner's bitstream built with --ties random only, and lowest only on one built without")
    r.add_argument("--q-bits", metavar="W", type=int_arg, default=16, help="width of a Q value (default 16)")
    r.add_argument("--q-frac", metavar="F", type=int_arg, default=None, help="fraction bits (default as qaccel learn)")
    r.add_argument("--qtable-init", metavar="Q.npy", help="start from this float table instead of zeros")
    r.add_argument("--slippery", action="store_true", help="FrozenLake-style 1/3 slip (docs/spec.md section 7)")
    r.add_argument("--seed", metavar="S", type=int_arg, default=1, help="xorshift32 seed (default 1)")
    r.add_argument("--actions", type=int_arg, choices=(4, 8), default=None, help="action set (default 4)")
    r.add_argument("--episode-bits", type=int_arg, help="episode counter width (default: 8, or wider to fit)")
    r.add_argument("--step-bits", type=int_arg, help="step counter width (default: 8, or wider to fit)")
    r.add_argument("--baud", type=float_arg, default=115200, help="UART rate (default 115200)")
    r.add_argument("--window", type=int_arg, default=WINDOW, help=f"records in flight at most (default {WINDOW})")
    r.add_argument("--timeout", type=float_arg, default=1.0, help="seconds to wait for a reply (default 1)")
    r.add_argument("--lag", metavar="D", type=int_arg, default=0,
                   help="updates a read may miss (docs/spec.md 9.8): 0 (exact, default), or 3 on the pipelined "
                        "learner's bitstream")
    r.add_argument("--learner", choices=("classic", "pipelined"), default=None,
                   help="the learner: with --port sim the design simulated (default pipelined, classic for "
                        "SARSA); on a board its bitstream's, which INFO names (given, it must match)")
    r.add_argument("--json", action="store_true",
                   help='print {"episodes", "q", "policy", "saturated", "cycles", "backend": "board"}')
    r.add_argument("--no-check", action="store_true", help="do not compare with the fixed-point model")
    r.add_argument("--rows", type=int_arg, default=20, help="table rows to print without --json (default: 20)")
    r.set_defaults(_board=run_learn, ecc="none")


def sim_options(learner, grid, cfg):
    """The forms of the pipelined learner ``--port sim`` simulates for the run ``cfg`` on ``grid``, as
    ``qaccel board build`` would build them (``BoardDesign``'s ``walls``, ``random_ties``, ``random_starts``):
    the walls form for a map with walls, random ties and exploring starts when the run asks for them; none
    for the classic learner, whose bitstream has none of them."""
    if learner != "pipelined":
        return {}
    return {"walls": grid.has_walls, "random_ties": cfg.ties == "random", "random_starts": cfg.starts == "random"}


def run_learn(args):
    grid = get_map(args)
    check_link_options(args)
    cfg, q_init = config_and_table(args, grid)
    if args.port == "sim":
        # the default: the pipelined learner's bitstream (docs/spec.md 9.9), the classic one's for SARSA, which
        # the pipelined learner's bitstream is built without
        learner = args.learner or ("classic" if cfg.algo == "sarsa" else "pipelined")
        design = BoardDesign(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                             step_bits=cfg.step_bits, clk_hz=SIM_CLOCK_HZ, divisor=SIM_DIVISOR,
                             timeout=SIM_TIMEOUT_CYCLES, learn=True, learner=learner,
                             **sim_options(learner, grid, cfg))
        board = Board(SimSerial(design), timeout=0.05, name="--port sim")
    else:
        if not args.baud > 0:
            raise UserError(f"--baud {args.baud}: expected a positive rate")
        board = Board.open(args.port, args.baud, timeout=args.timeout)
    with board:
        if args.learner is not None and board.info().pipelined != (args.learner == "pipelined"):
            raise UserError(f"--learner {args.learner}: {args.port} runs the "
                            f"{'pipelined' if board.info().pipelined else 'classic'} learner's bitstream")
        result = board.learn(grid, cfg, q_init, window=args.window)
    status = 0
    if not args.no_check:
        want, _ = learn_on("model", grid, cfg, q_init)
        diff = first_learn_difference(result, want)
        if diff:
            print(f"qaccel board learn: MISMATCH with the reference model: {diff}", file=sys.stderr)
            status = 1
    if result.saturated:
        print(f"qaccel board learn: warning: updates clamped at the {cfg.q_bits}-bit range", file=sys.stderr)
    if args.json:
        print(json.dumps(as_json(result, result.cycles, "board")))
    else:
        print(format_records(result.records, args.rows))
        wins = sum(r.reward for r in result.records)
        print(f"{'Q-learning' if cfg.algo == 'q' else 'SARSA'} on the board: success rate "
              f"{wins / len(result.records):.4f} ({wins}/{len(result.records)}), {result.cycles} clock cycles "
              f"(waiting for the link included); max |Q| {int(np.abs(result.q).max())}")
        if not args.no_check and status == 0:
            print("records, Q-table, policy and saturation equal the reference model")
    return status
