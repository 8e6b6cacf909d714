"""Arguments several commands share, their conversion into checked objects, and the output files
of ``-o Q.npy`` (``train``, ``learn``)."""

import argparse
import os
from pathlib import Path

from ..ecc import MODES as ECC_MODES
from ..errors import UserError
from ..maps import load_map, parse_start
from ..qtable import ORDERS, load_qtable
from ..runconfig import ARCHS, RunConfig


def int_arg(text):
    """An integer option; decimal or 0x hex. argparse turns the ValueError into an exit-2 message."""
    for base in (0, 10):  # 0x1F, 0b101, and plain decimals such as 010
        try:
            return int(text, base)
        except ValueError:
            pass
    raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")


def float_arg(text):
    """A float option; argparse turns the ValueError into an exit-2 message."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def add_map(p):
    p.add_argument("--map", required=True, metavar="NAME_OR_FILE",
                   help="built-in map (thesis4x4, frozenlake8x8, warehouse8x8) or a map file")
    p.add_argument("--start", metavar="A,B", help="start position (row, column); overrides the map's S")


def add_qtable(p, required=True):
    p.add_argument("--qtable", required=required, metavar="Q.npy", help="Q-table (.npy, rows*cols x 4 or 8)")
    p.add_argument("--qtable-order", choices=ORDERS, default="qaccel",
                   help="column order of --qtable: qaccel (L,R,U,D / docs/spec.md 8-action) or gymnasium (L,D,R,U)")


def add_run(p):
    p.add_argument("--episodes", type=int_arg, required=True, help="episodes to run")
    p.add_argument("--max-steps", type=int_arg, required=True, help="step limit per episode")
    p.add_argument("--epsilon", type=int_arg, default=0,
                   help="epsilon-greedy threshold 0..65535 (probability E/65536); default 0")
    p.add_argument("--seed", type=int_arg, default=1, help="xorshift32 seed, non-zero 32-bit; default 1")
    p.add_argument("--slippery", action="store_true", help="FrozenLake-style 1/3 slip (docs/spec.md section 7)")
    p.add_argument("--episode-bits", type=int_arg, help="episode counter width (default: 8, or wider to fit)")
    p.add_argument("--step-bits", type=int_arg, help="step counter width (default: 8, or wider to fit)")


def add_arch(p):
    p.add_argument("--arch", choices=ARCHS, default="thesis",
                   help="inference top: thesis (one-cycle step, asynchronous memories) or pipelined "
                        "(block-RAM reads, two stages; docs/spec.md section 4.2); default thesis")


def add_agents(p):
    p.add_argument("--agents", type=int_arg, default=1,
                   help="agents interleaved on one datapath: 1, or 2 with --arch pipelined (docs/spec.md section "
                        "4.3); default 1")


def add_ecc(p):
    p.add_argument("--ecc", choices=ECC_MODES, default="none",
                   help="code of the memories (docs/spec.md section 10): none, parity (detects a flipped bit) "
                        "or secded (corrects one, detects two); default none")


def add_quiet(p, help="print nothing on success, no progress lines"):
    """``--quiet``: no summary on stdout and no progress lines (:func:`qaccel.tools.quiet`); warnings and
    errors still go to stderr, the exit status is unchanged."""
    p.add_argument("--quiet", action="store_true", help=help)


def get_map(args):
    start = parse_start(args.start) if args.start else None
    return load_map(args.map, start)


def get_qtable(args, grid):
    return load_qtable(args.qtable, grid.n_states, args.qtable_order)


def get_run(args):
    return RunConfig.make(args.episodes, args.max_steps, args.epsilon, args.seed, args.slippery,
                          args.episode_bits, args.step_bits, getattr(args, "arch", "thesis"),
                          getattr(args, "agents", 1), getattr(args, "ecc", "none"))


# ---------------------------------------------------------------- output files of -o Q.npy

def outputs(out):
    """The output paths for ``-o out``: a dict with keys npy, log, curve, path, policy."""
    from sw.train import run_paths  # on first use: sw.train imports numba (qaccel --help imports every command)

    from ..pictures.policy_map import policy_png

    npy = Path(out)
    if npy.name in ("", ".", "..") or str(out).endswith(("/", "\\")):
        raise UserError(f"-o {out!r}: expected a file name such as q.npy")
    paths = run_paths(npy)
    return {**paths, "policy": policy_png(paths["npy"])}


def check_writable(paths):
    """Refuse (exit 2, ``-o: ...``) a path that is a directory or cannot be written; create missing parents."""
    for p in paths:
        parent = p.parent
        if p.is_dir():
            raise UserError(f"-o: {p} is a directory; expected a file name such as {p / 'Q.npy'}")
        if not parent.is_dir():
            try:
                parent.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise UserError(f"-o: cannot create the directory {parent} for {p} ({err.strerror})") from None
        if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
            raise UserError(f"-o: cannot write {p}: permission denied")


def write_outputs(args, out, grid, table, records, title, extra=None):
    """``-o``: the float ``table``, the learning curve of ``records``, the policy map, and each
    ``extra`` path -> array; a file that cannot be written is exit 2."""
    import numpy as np
    from sw.plots import success_curve

    from ..pictures.policy_map import policy_map
    try:
        np.save(out["npy"], table)
        for path, array in (extra or {}).items():
            np.save(path, array)
        success_curve(records, out["curve"], title)
        policy_map(grid, table, out["policy"], f"learned: {title}")
    except OSError as err:
        raise UserError(f"-o: cannot write {err.filename or args.out}: {err.strerror or err}") from None
