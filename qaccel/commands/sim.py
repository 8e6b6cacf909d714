"""``qaccel sim``: run a policy on a backend; hardware backends are checked against the model."""

import json
import sys

from ..errors import UserError
from qaccel.report.table import format_records
from qaccel.backends.registry import names
from qaccel.runs.inference import sim_job
from ..pack import pack, saturation_warning
from ..tools import quiet
from .common import (add_agents, add_arch, add_ecc, add_map, add_qtable, add_quiet, add_run, get_map, get_qtable,
                     get_run, int_arg)

HELP = "simulate a trained policy (model, amaranth, iverilog, gate or verilator backend)"


def add_arguments(p):
    add_map(p, starts=True)
    add_qtable(p)
    add_run(p)
    add_arch(p)
    add_agents(p)
    add_ecc(p)
    p.add_argument("--backend", choices=names("inference"), default="model", help="default: model")
    p.add_argument("--json", action="store_true", help='print {"episodes": [...], "cycles": ..., "backend": ...}')
    p.add_argument("--vcd", metavar="FILE", help="write a waveform (amaranth backend)")
    p.add_argument("--no-check", action="store_true", help="do not compare a hardware backend with the model")
    p.add_argument("--rows", type=int_arg, default=20, help="table rows to print without --json (default: 20)")
    add_quiet(p)


def run(args):
    grid = get_map(args)
    q = get_qtable(args, grid)
    cfg = get_run(args)
    if args.rows < 0:
        raise UserError(f"--rows {args.rows}: expected 0 or more")
    options = {}
    if args.vcd:
        if args.backend != "amaranth":
            raise UserError(f"--vcd: waveforms come from the amaranth backend, not {args.backend}")
        try:
            with open(args.vcd, "w"):
                pass
        except OSError as err:
            raise UserError(f"--vcd {args.vcd}: cannot write the waveform ({err.strerror})") from None
        options["vcd"] = args.vcd
    if args.ecc != "none" and args.backend == "model":
        raise UserError(f"--ecc {args.ecc}: the model has no memories to protect; give a hardware --backend")
    if args.backend != "model":
        image = options["image"] = pack(grid, q)
        if saturation_warning(image):
            print(saturation_warning(image), file=sys.stderr)
    if args.backend == "amaranth":
        options["progress"] = not args.json and not args.quiet and sys.stderr.isatty()
    with quiet(args.quiet):
        result = sim_job(args.backend, grid, q, cfg, check=not args.no_check, **options)
    if result.difference:
        print(f"qaccel sim: MISMATCH with the reference model: {result.difference}", file=sys.stderr)
    if not args.quiet:
        print_result(args, result)
    return 1 if result.difference else 0


def print_result(args, result):
    """The JSON object, or the records' table and the summary."""
    if args.json:
        print(json.dumps(result.as_json()))
        return
    print(format_records(result.records, args.rows))
    if result.cycles is not None:
        print(f"{result.cycles} clock cycles for {sum(r.steps for r in result.records)} steps "
              f"({args.backend} backend)")
    if result.ecc_summary():
        print(result.ecc_summary())
    if result.checked and not result.difference:
        print("records equal the reference model")
