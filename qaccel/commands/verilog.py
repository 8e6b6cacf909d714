"""``qaccel verilog``: the accelerator's Verilog, its memory images and a testbench."""

from ..pack import pack, saturation_warning
from ..runconfig import DEFAULT_COUNTER_BITS, RunConfig
from qaccel.backends.verilog import LINT_WAIVERS, write_verilog
from ..word import DEFAULT_VALUE_BITS
from .common import add_agents, add_arch, add_ecc, add_map, add_qtable, get_map, get_qtable, int_arg

HELP = "write the accelerator's Verilog (qaccel_top.v), memory images and testbench (tb_qaccel.v)"


def add_arguments(p):
    add_map(p)
    add_qtable(p)
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory")
    add_arch(p)
    add_agents(p)
    add_ecc(p)
    p.add_argument("--value-bits", type=int_arg, default=DEFAULT_VALUE_BITS, help="value width V")
    p.add_argument("--episode-bits", type=int_arg, default=DEFAULT_COUNTER_BITS,
                   help=f"episode counter width (default {DEFAULT_COUNTER_BITS})")
    p.add_argument("--step-bits", type=int_arg, default=DEFAULT_COUNTER_BITS,
                   help=f"step counter width (default {DEFAULT_COUNTER_BITS})")


def run(args):
    grid = get_map(args)
    image = pack(grid, get_qtable(args, grid), args.value_bits)
    # Only the widths matter here; RunConfig checks their range.
    widths = RunConfig.make(1, 1, episode_bits=args.episode_bits, step_bits=args.step_bits, arch=args.arch,
                            agents=args.agents, ecc=args.ecc)
    paths = write_verilog(image, widths, args.out)
    if saturation_warning(image):
        print(saturation_warning(image))
    print(f"wrote {', '.join(p.name for p in paths.values())} into {args.out}")
    print(f"lint: verilator --lint-only -Wall {' '.join('-Wno-' + w for w in LINT_WAIVERS)} {paths['top'].name}")
    print(f"run:  iverilog -g2012 -o sim {paths['tb'].name} {paths['top'].name} && "
          f"vvp sim +episodes=5 +max_steps=100 +start_a={grid.start[0]} +start_b={grid.start[1]}")
    return 0
