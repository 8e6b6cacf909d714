"""``qaccel faults``: a fault-injection campaign on the accelerator's memories (docs/spec.md section 10.4)."""

import json

from ..ecc import MODES as ECC_MODES
from ..errors import UserError
from qaccel.runs.faults import FAULT_BACKENDS, campaign
from ..pack import pack
from ..runconfig import RunConfig
from ..tools import quiet
from .common import add_arch, add_map, add_qtable, add_quiet, float_arg, get_map, get_qtable, int_arg

HELP = "inject bit flips into the memories during runs and count masked, corrected, detected and silent outcomes"

#: Contract field -> flag (RunConfig.make's fields as this command sets them).
FLAGS = {"episodes": "--episodes", "max_steps": "--max-steps", "epsilon": "--epsilon", "ecc": "--ecc"}


def add_arguments(p):
    add_map(p)
    add_qtable(p)
    p.add_argument("--ecc", required=True, choices=ECC_MODES, help="code of the memories: none, parity or secded")
    p.add_argument("--upsets", type=int_arg, required=True, metavar="N", help="runs, each with one upset (see --rate)")
    p.add_argument("--bits", type=int_arg, choices=(1, 2), default=1, help="bits flipped in the word hit (default 1)")
    p.add_argument("--seed", type=int_arg, default=1, help="seed of the campaign's choices (default 1)")
    p.add_argument("--rate", type=float_arg, default=1.0, metavar="P",
                   help="probability that a run gets its upset, 0..1 (default 1; the others are control runs)")
    p.add_argument("--memory", default="all", metavar="env|policy|all",
                   help="memory hit: env, policy or all (default all, each stored bit equally likely)")
    p.add_argument("--at", type=int_arg, metavar="C", help="cycle of every upset (default: uniform over the run)")
    p.add_argument("--episodes", type=int_arg, default=10, help="episodes per run (default 10)")
    p.add_argument("--max-steps", type=int_arg, default=100, help="step limit (default 100)")
    p.add_argument("--epsilon", type=int_arg, default=0, help="epsilon-greedy threshold 0..65535 (default 0)")
    p.add_argument("--slippery", action="store_true", help="slippery moves (docs/spec.md section 7)")
    add_arch(p)
    p.add_argument("--backend", choices=FAULT_BACKENDS, default="verilator",
                   help="verilator (default, fast) or amaranth (the same upsets in amaranth.sim)")
    p.add_argument("--json", action="store_true", help="print the counts as one JSON object")
    add_quiet(p)


def run(args):
    grid = get_map(args)
    q = get_qtable(args, grid)
    if args.seed < 0:
        raise UserError(f"--seed {args.seed}: expected 0 or more")
    cfg = RunConfig.make(args.episodes, args.max_steps, args.epsilon, 1, args.slippery, arch=args.arch, ecc=args.ecc)
    with quiet(args.quiet):
        result = campaign(grid, q, pack(grid, q), cfg, args.upsets, args.bits, args.rate, args.memory, args.at,
                          args.seed, args.backend)
    if not args.quiet:
        print(json.dumps(result.as_json()) if args.json else result.summary())
    return 1 if result.unexpected else 0
