"""``qaccel pack``: map + Q-table -> env.hex, policy.hex, image.json."""

from ..pack import pack, saturation_warning, write_image
from ..word import DEFAULT_VALUE_BITS
from .common import add_map, add_qtable, get_map, get_qtable, int_arg

HELP = "pack a map and a Q-table into memory images (env.hex, policy.hex, image.json)"


def add_arguments(p):
    add_map(p)
    add_qtable(p)
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--value-bits", type=int_arg, default=DEFAULT_VALUE_BITS,
                   help=f"value width V of a policy word (default {DEFAULT_VALUE_BITS})")
    p.add_argument("--frac-bits", type=int_arg, help="fractional bits F (default: the largest that fits)")


def run(args):
    grid = get_map(args)
    image = pack(grid, get_qtable(args, grid), args.value_bits, args.frac_bits)
    write_image(image, args.out)
    m = image.meta
    print(f"packed {grid.name} ({grid.rows}x{grid.cols}, {image.n_actions} actions) into {args.out}: "
          f"{m['depth']} words, {m['word_bits']}-bit policy words, V={m['value_bits']} F={m['frac_bits']}, "
          f"worst quantisation error {m['max_quant_error']:.3g}")
    if saturation_warning(image):
        print(saturation_warning(image))
    return 0
