"""``qaccel paths``: the greedy path of a table from every free cell, beside the shortest (docs/spec.md
section 11.4); on a hardware backend every start runs on the accelerator and is checked against the model."""

import json
import sys
from pathlib import Path

from qaccel.backends.registry import names
from qaccel.runs.paths import paths_job

from ..errors import UserError
from ..maps import cell_name
from ..tools import quiet
from .common import add_map, add_qtable, add_quiet, check_writable, get_map, get_qtable, int_arg

HELP = "the greedy path of a Q-table from every free cell, beside the shortest (docs/spec.md section 11.4)"

#: Contract field -> flag.
FLAGS = {"max_steps": "--max-steps"}


def add_arguments(p):
    add_map(p)
    add_qtable(p)
    p.add_argument("--actions", type=int_arg, choices=(4, 8), default=None,
                   help="action set; must be the table's (default: the table's number of columns)")
    p.add_argument("--max-steps", type=int_arg, default=None, metavar="L",
                   help="step limit of a path (default: rows * cols of the map)")
    p.add_argument("--backend", choices=names("paths"), default="model",
                   help="default: model; a hardware backend runs every start in one simulation, checked "
                        "against the model")
    p.add_argument("--picture", metavar="PNG",
                   help="also draw the map with the policy's arrows, the cells whose path is not optimal and "
                        "a heat map of path-length excess (docs/spec.md 11.4) into PNG")
    p.add_argument("--json", action="store_true",
                   help='print {"starts": [...], "optimal_fraction": ..., "backend": ...}')
    add_quiet(p)


def start_line(start):
    """One text line of a :class:`sw.paths.StartPath`: its name, its path, its length beside the shortest."""
    shortest = "none (no E can be reached)" if start.shortest is None else str(start.shortest)
    if start.length is None:
        outcome = f"fails ({start.path.why()})"
    else:
        outcome = f"length {start.length}" + ("" if start.optimal else " (not optimal)")
    path = " -> ".join(cell_name(*c) for c in start.path.cells)
    return f"{cell_name(*start.cell)}: {path}  {outcome}, shortest {shortest}"


def summary_line(plan):
    """The last text line: the fraction of optimal starts among those that can reach E."""
    reach, optimal, failed = len(plan.reachable), len(plan.optimal), len(plan.failed)
    return (f"optimal fraction {plan.optimal_fraction:.4f}: {optimal} of the {reach} starts that can reach E "
            f"take a shortest path; {failed} of {len(plan.starts)} paths fail")


def run(args):
    grid = get_map(args, random_starts=True)   # every free cell is a start: the map needs no S
    q = get_qtable(args, grid)
    if args.actions is not None and args.actions != q.shape[1]:
        raise UserError(f"--actions {args.actions}: the Q-table {args.qtable} has {q.shape[1]} actions")
    if args.picture:
        try:
            check_writable([Path(args.picture)])
        except UserError as err:
            raise UserError(str(err).replace("-o:", "--picture:", 1)) from None
    with quiet(args.quiet):
        result = paths_job(args.backend, grid, q, args.max_steps)
    if args.picture:
        from qaccel.pictures.paths import paths_picture  # matplotlib, only when a picture is asked for
        paths_picture(grid, q, result.plan, args.picture)
    if result.difference:
        print(f"qaccel paths: MISMATCH with the reference model: {result.difference}", file=sys.stderr)
    if not args.quiet:
        if args.json:
            print(json.dumps(result.as_json()))
        else:
            print("\n".join(start_line(s) for s in result.plan.starts))
            if result.checked and not result.difference:
                print(f"paths on the {result.backend} backend equal the reference model")
            print(summary_line(result.plan))
    return 1 if result.difference else 0
