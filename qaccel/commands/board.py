"""``qaccel board``: build a bitstream for a real board (``build``) and run a policy on it over
the UART (``run``); docs/board.md and docs/uart.md."""

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from gateware.link.board import BoardDesign

from ..board.build import BOARDS, DEFAULT_BAUD, DEFAULT_TIMEOUT_MS, build_board
from ..board.driver import WINDOW, Board
from ..board.sim_port import SimSerial
from ..errors import UserError
from ..learnconfig import TIES
from ..maps import STARTS, build_name
from qaccel.report.metrics import write_metrics
from ..pack import pack, saturation_warning
from ..record import as_dicts
from qaccel.report.table import format_records
from ..runconfig import ARCHS, DEFAULT_COUNTER_BITS, RunConfig
from qaccel.runs.inference import first_difference, run_model
from ..tools import quiet
from ..word import DEFAULT_VALUE_BITS
from .board_learn import add_learn_parser, add_port, check_link_options
from .common import add_map, add_qtable, add_quiet, add_run, float_arg, get_map, get_qtable, get_run, int_arg

HELP = "real boards: build a bitstream (build), run a policy (run) or learn (learn) over the UART"

#: ``--port sim``: the complete board design in the Amaranth simulator (clock, cycles per bit, time-out).
SIM_CLOCK_HZ, SIM_DIVISOR, SIM_TIMEOUT_CYCLES = 1_000_000, 4, 400


def add_arguments(p):
    sub = p.add_subparsers(dest="board_command", metavar="SUBCOMMAND", parser_class=type(p))
    sub.required = True
    b = sub.add_parser("build", help="build the accelerator's bitstream for a board (amaranth-boards, YoWASP)",
                       description="build the accelerator for a map into a bitstream: report.json, metrics.json")
    b.add_argument("--board", required=True, choices=tuple(BOARDS), help="the board")
    add_map(b)
    add_qtable(b, required=False)
    b.add_argument("--actions", type=int_arg, choices=(4, 8), default=None,
                   help="action count without --qtable (default 4; the policy memory then starts all 0)")
    b.add_argument("--clock-mhz", type=float_arg, default=None,
                   help="the accelerator's clock, made by the PLL (default: the board's, docs/board.md); "
                        "the UART and host link run at the board's oscillator")
    b.add_argument("--baud", type=float_arg, default=DEFAULT_BAUD, help=f"UART rate (default {DEFAULT_BAUD})")
    b.add_argument("--frame-timeout-ms", type=float_arg, default=DEFAULT_TIMEOUT_MS,
                   help=f"frame time-out of the protocol engine (default {DEFAULT_TIMEOUT_MS:g} ms)")
    b.add_argument("--value-bits", type=int_arg, default=DEFAULT_VALUE_BITS,
                   help=f"value width V of the policy word (default {DEFAULT_VALUE_BITS})")
    b.add_argument("--episode-bits", type=int_arg, default=DEFAULT_COUNTER_BITS,
                   help=f"episode counter width (default {DEFAULT_COUNTER_BITS})")
    b.add_argument("--step-bits", type=int_arg, default=DEFAULT_COUNTER_BITS,
                   help=f"step counter width (default {DEFAULT_COUNTER_BITS})")
    add_board_top(b)
    b.add_argument("--learn", action="store_true",
                   help="the on-chip learner instead of an inference top (docs/uart.md; qaccel board learn)")
    b.add_argument("--q-bits", metavar="W", type=int_arg, default=16, help="with --learn: Q value width (default 16)")
    b.add_argument("--learner", choices=("classic", "pipelined"), default=None,
                   help="with --learn: the pipelined learner (default, docs/spec.md 9.9: its tables in block RAM, "
                        "exact or --lag 3; docs/board.md) or the classic one (ULX3S only)")
    b.add_argument("--ties", choices=TIES, default=TIES[0],
                   help="with --learn --learner pipelined: random builds the learner with random ties (docs/spec.md "
                        "section 11.3), which qaccel board learn --ties random then runs (and --ties lowest not); "
                        "default lowest")
    b.add_argument("--starts", choices=STARTS, default=STARTS[0],
                   help="with --learn --learner pipelined: random builds the learner with exploring starts "
                        "(docs/spec.md section 11.2), which qaccel board learn then runs with --starts random or "
                        "fixed; default fixed")
    b.add_argument("--seed", type=int_arg, default=1, help="nextpnr placement seed (default 1)")
    b.add_argument("-o", "--out", metavar="DIR", help="output directory (default build/NAME/board_BOARD)")
    add_quiet(b)
    b.set_defaults(_board=run_build)

    r = sub.add_parser("run", help="run a policy on a programmed board over its UART",
                       description="load the map and policy into a programmed board, run, and compare its "
                                   "records with the reference model")
    add_port(r, "the board design")
    add_map(r)
    add_qtable(r)
    add_run(r)
    r.add_argument("--baud", type=float_arg, default=DEFAULT_BAUD, help=f"UART rate (default {DEFAULT_BAUD})")
    r.add_argument("--value-bits", type=int_arg, default=None,
                   help="value width V of the policy words (default: the bitstream's, from INFO)")
    add_board_top(r, " (with --port sim: the design simulated; a real board runs its bitstream's, INFO says how many agents)")
    r.add_argument("--window", type=int_arg, default=WINDOW, help=f"records in flight at most (default {WINDOW})")
    r.add_argument("--timeout", type=float_arg, default=1.0, help="seconds to wait for a reply (default 1)")
    r.add_argument("--no-load", action="store_true", help="use the memories as they are on the board")
    r.add_argument("--json", action="store_true", help='print {"episodes": [...], "cycles": ..., "backend": "board"}')
    r.add_argument("--no-check", action="store_true", help="do not compare with the reference model")
    r.add_argument("--rows", type=int_arg, default=20, help="table rows to print without --json (default: 20)")
    r.set_defaults(_board=run_run)
    add_learn_parser(sub, type(p))


def add_board_top(p, note=""):
    """``--arch`` and ``--agents`` of the board design: the pipelined top by default (docs/board.md)."""
    p.add_argument("--arch", choices=ARCHS, default="pipelined",
                   help="inference top: pipelined (block-RAM reads, docs/spec.md 4.2; the default) or thesis" + note)
    p.add_argument("--agents", type=int_arg, default=1,
                   help="agents: 1, or 2 interleaved with --arch pipelined (docs/spec.md 4.3); default 1")


def board_top(args):
    """The checked ``(arch, agents)`` of ``args`` (exit 2 naming the flag)."""
    RunConfig.make(1, 1, arch=args.arch, agents=args.agents)
    return args.arch, args.agents


def run(args):
    return args._board(args)


def _outdir(path):
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"-o {path}: cannot create the output directory ({err.strerror})") from None
    return path


def run_build(args):
    grid = get_map(args)
    if args.qtable:
        q = get_qtable(args, grid)
        if args.actions is not None and args.actions != q.shape[1]:
            raise UserError(f"--actions {args.actions}: the Q-table {args.qtable} has {q.shape[1]} actions")
    else:
        q = np.zeros((grid.n_states, args.actions or 4))
    RunConfig.make(1, 1, episode_bits=args.episode_bits, step_bits=args.step_bits)   # checks the widths
    arch, agents = board_top(args)
    if args.learner is not None and not args.learn:
        raise UserError(f"--learner {args.learner}: a learner is built with --learn")
    if args.learn and not 2 <= args.q_bits <= 32:
        raise UserError(f"--q-bits {args.q_bits}: expected 2..32")
    image = pack(grid, q, args.value_bits)
    if saturation_warning(image):
        print(saturation_warning(image), file=sys.stderr)
    out = _outdir(Path(args.out or Path("build") / build_name(args.map) / f"board_{args.board}"))
    if not args.quiet:
        print(f"{args.board}: building {grid.name} ({grid.rows}x{grid.cols}, {image.n_actions} actions) into "
              f"{out} ...", file=sys.stderr)
    try:
        with quiet(args.quiet):
            rep = build_board(args.board, image, out, episode_bits=args.episode_bits, step_bits=args.step_bits,
                              clock_mhz=args.clock_mhz, baud=args.baud, timeout_ms=args.frame_timeout_ms,
                              map_name=grid.name, seed=args.seed, arch=arch, agents=agents, learn=args.learn,
                              q_bits=args.q_bits, learner=args.learner or "pipelined", ties=args.ties,
                              starts=args.starts)
    except UserError as err:
        if (out / "report.json").is_file():
            _write_metrics(out, json.loads((out / "report.json").read_text()))
        raise err from None
    _write_metrics(out, rep.__dict__)
    if not args.quiet:
        print_build(rep, out)
    return 0


def print_build(rep, out):
    """``board build``'s summary: utilisation, clocks and timing, UART, pins, the files written."""
    u = rep.utilization
    print(f"{rep.board} ({rep.device}): {rep.logic_cells} of {rep.logic_cells_available} logic cells, "
          f"{rep.brams} block RAMs; " + ", ".join(f"{k} {v['used']}/{v['available']}" for k, v in sorted(u.items())))
    pll = ("board clock, no PLL" if rep.pll is None else
           f"the board's {rep.board_clock_mhz:g} MHz divided by {rep.pll['n']} in the fabric" if "n" in rep.pll else
           f"PLL from {rep.board_clock_mhz:g} MHz")
    print(f"accelerator clock {rep.clock_mhz:.3f} MHz ({pll}); achieved Fmax {rep.fmax_mhz:.2f} MHz: timing met"
          + (" (critical path: {} -> {})".format(*rep.critical_path["blocks"]) if rep.critical_path else ""))
    print(f"host link clock {rep.board_clock_mhz:g} MHz (the board's); achieved Fmax {rep.link_fmax_mhz:.2f} MHz")
    print(f"top: {rep.arch}, {rep.agents} agent(s)" + (f"; --ties {rep.ties}, --starts {rep.starts}"
                                                       if rep.arch == "plearner" else ""))
    print(f"UART {rep.baud:.0f} baud (divisor {rep.divisor}, {rep.baud_error:+.2%}): {rep.records_per_second:.0f} "
          f"records/s; loading " + ", ".join(f"the {'Q-table' if k == 'q' else k} {v * 1e3:.1f} ms"
                                             for k, v in rep.load_seconds.items()) + " (wire time)")
    print(f"LEDs: busy = {rep.leds['busy']}, done = {rep.leds['done']}; UART pins rx {rep.pins.get('rx')}, "
          f"tx {rep.pins.get('tx')}")
    print(f"wrote {out / rep.bitstream}, {out / 'report.json'} and {out / 'metrics.json'}")


def _write_metrics(out, r):
    write_metrics(out / "metrics.json", {
        "qaccel__board__clock__mhz": r["clock_mhz"],
        "qaccel__board__fmax__mhz": r["fmax_mhz"],
        "qaccel__board__link_clock__mhz": r["board_clock_mhz"],
        "qaccel__board__link_fmax__mhz": r["link_fmax_mhz"],
        "qaccel__board__timing_met": bool(r["timing_met"]),
        "qaccel__board__logic_cell__count": r["logic_cells"],
        "qaccel__board__bram__count": r["brams"],
        "qaccel__board__spram__count": r.get("sprams", 0),
        "qaccel__board__uart__baud": r["baud"],
        "qaccel__board__records_per_second": r["records_per_second"],
        "qaccel__board__load_env__seconds": r["load_seconds"]["env"],
        **({"qaccel__board__load_q__seconds": r["load_seconds"]["q"]} if "q" in r["load_seconds"] else
           {"qaccel__board__load_policy__seconds": r["load_seconds"]["policy"]}),
        "qaccel__board__build__seconds": r["seconds"],
    })


def _open(args, image, cfg):
    if args.port == "sim":
        mm = image.memmap
        design = BoardDesign(mm.rows, mm.cols, image.n_actions, image.value_bits,
                             episode_bits=max(DEFAULT_COUNTER_BITS, cfg.episode_bits),
                             step_bits=max(DEFAULT_COUNTER_BITS, cfg.step_bits),
                             clk_hz=SIM_CLOCK_HZ, divisor=SIM_DIVISOR, timeout=SIM_TIMEOUT_CYCLES,
                             arch=args.arch, agents=args.agents)
        return Board(SimSerial(design), timeout=0.05, name="--port sim")
    if not args.baud > 0:
        raise UserError(f"--baud {args.baud}: expected a positive rate")
    return Board.open(args.port, args.baud, timeout=args.timeout)


def run_run(args):
    grid = get_map(args)
    q = get_qtable(args, grid)
    cfg = get_run(args)
    board_top(args)
    check_link_options(args)
    value_bits = DEFAULT_VALUE_BITS if args.value_bits is None else args.value_bits
    image = pack(grid, q, value_bits)
    with _open(args, image, cfg) as board:
        info = board.info()
        if args.value_bits is None and info.word_bits != image.word_bits:
            image = pack(grid, q, info.word_bits - image.word_bits + value_bits)   # the bitstream's V
        if saturation_warning(image):
            print(saturation_warning(image), file=sys.stderr)
        result = board.run(image, grid.start, cfg, window=args.window, load=not args.no_load)
        if info.agents != cfg.agents:          # the bitstream's agents, for the model
            cfg = dataclasses.replace(cfg, arch="pipelined", agents=info.agents)
    status = 0
    if not args.no_check:
        diff = first_difference(result.records, run_model(grid, q, cfg))
        if diff:
            print(f"qaccel board run: MISMATCH with the reference model: {diff}", file=sys.stderr)
            status = 1
    if args.json:
        print(json.dumps({"episodes": as_dicts(result.records, agent=cfg.agents == 2), "cycles": result.cycles,
                          "backend": "board"}))
    else:
        print(format_records(result.records, args.rows))
        print(f"{result.cycles} clock cycles on the board for {sum(r.steps for r in result.records)} steps "
              f"(waiting for the link included)")
        if not args.no_check and status == 0:
            print("records equal the reference model")
    return status
