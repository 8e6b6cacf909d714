"""Arguments several commands share, their conversion into checked objects, and the output files
of ``-o Q.npy`` (``train``, ``learn``)."""

import argparse
import math
import os
import re
from pathlib import Path

from ..actions import action_set
from ..ecc import MODES as ECC_MODES
from ..errors import UserError
from ..maps import BUILTIN, STARTS, MapOptions, cell_name, load_map, parse_start, shortest_lengths
from ..qtable import ORDERS, load_qtable
from ..rewards import PRESETS, Rewards
from ..runconfig import ARCHS, RunConfig
from ..tiles import Tile
from ..word import greedy_actions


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


#: What argparse reads as a value though it starts with ``-``: a negative number, or a pair X,Y whose X is one.
NEGATIVE_VALUE = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.]+(e[-+]?\d+)?,\S*$")


def xy_arg(text):
    """A point ``X,Y`` in metres (``--goal-xy``, ``--start-xy``): two finite numbers."""
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers X,Y (metres), got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"expected two finite numbers X,Y (metres), got {text!r}")
    return x, y


def add_map(p, starts=False):
    """``--map``, ``--start`` and the map options of docs/spec.md section 11.5 (``--goal``, ``--cell-size``,
    ``--goal-xy``, ``--start-xy``, ``--scen``, ``--scen-index``); with ``starts`` also ``--starts``
    (section 11.2). :func:`get_map` reads them all."""
    # A point X,Y with a negative X (``--start-xy -1.5,2``) is a value, not an option: argparse's own
    # test takes only a plain negative number so.
    p._negative_number_matcher = NEGATIVE_VALUE
    p.add_argument("--map", required=True, metavar="NAME_OR_FILE",
                   help=f"built-in map ({', '.join(BUILTIN)}) or a map file: text, Moving AI "
                        "(.map) or ROS map_server (.yaml)")
    p.add_argument("--start", metavar="A,B", help="start position (row, column); overrides the map's S")
    p.add_argument("--goal", metavar="A,B", action="append", default=[],
                   help="make the cell (row, column) a goal E; repeatable")
    if starts:
        p.add_argument("--starts", choices=STARTS, default="fixed",
                       help="fixed: every episode from the start (default); random: each episode from a free "
                            "cell drawn from the PRNG (docs/spec.md section 11.2)")
    p.add_argument("--cell-size", metavar="M", type=float_arg,
                   help="ROS map: metres a cell side, a whole multiple of the resolution (default: one pixel)")
    p.add_argument("--goal-xy", metavar="X,Y", type=xy_arg, action="append", default=[],
                   help="ROS map: the goal at (X, Y) metres in the map frame; repeatable")
    p.add_argument("--start-xy", metavar="X,Y", type=xy_arg, help="ROS map: the start at (X, Y) metres")
    p.add_argument("--scen", metavar="FILE", help="Moving AI map: a scenario file giving the start and the goal")
    p.add_argument("--scen-index", metavar="I", type=int_arg,
                   help="with --scen: the problem, counted from 0 after 'version 1' (default 0)")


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


def get_map(args, random_starts=None):
    """The checked :class:`~qaccel.maps.GridMap` of the :func:`add_map` options. ``random_starts`` None
    follows ``--starts`` (fixed where the command has none); True lets a map have no start (its
    first free cell stands in). ``--start`` or ``--start-xy`` with ``--starts random`` is exit 2."""
    starts = getattr(args, "starts", "fixed")
    if starts == "random":
        for flag, given in (("--start", args.start), ("--start-xy", getattr(args, "start_xy", None))):
            if given is not None:
                raise UserError(f"{flag} and --starts random: exploring starts draw every episode's start; "
                                f"give one of them (docs/spec.md section 11.2)")
    opts = MapOptions(start=parse_start(args.start) if args.start else None,
                      goals=tuple(parse_start(g, "--goal") for g in getattr(args, "goal", None) or ()),
                      random_starts=starts == "random" if random_starts is None else random_starts,
                      cell_size=getattr(args, "cell_size", None),
                      goal_xy=tuple(getattr(args, "goal_xy", None) or ()), start_xy=getattr(args, "start_xy", None),
                      scen=getattr(args, "scen", None), scen_index=getattr(args, "scen_index", None))
    return load_map(args.map, opts=opts)


def get_qtable(args, grid):
    return load_qtable(args.qtable, grid.n_states, args.qtable_order)


def get_run(args):
    return RunConfig.make(args.episodes, args.max_steps, args.epsilon, args.seed, args.slippery,
                          args.episode_bits, args.step_bits, getattr(args, "arch", "thesis"),
                          getattr(args, "agents", 1), getattr(args, "ecc", "none"), getattr(args, "starts", "fixed"))


#: The rewards a flag ``--reward-NAME`` sets (docs/spec.md sections 9.4 and 11.1).
REWARD_NAMES = ("step", "obstacle", "goal", "wall")


def rewards_from(args):
    """The :class:`~qaccel.rewards.Rewards` of ``--rewards PRESET`` with the ``--reward-NAME`` overrides.
    Without ``--reward-wall`` a blocked move earns the preset's wall reward where the preset names one
    (indoor), else the step reward, ``--reward-step`` included (docs/spec.md section 11.1: R_W = R_T)."""
    base = PRESETS[args.rewards]
    given = {name: getattr(args, f"reward_{name}", None) for name in REWARD_NAMES}
    values = {name: getattr(base, name) if v is None else v for name, v in given.items()}
    if given["wall"] is None and base.wall == base.step:
        values["wall"] = None  # follows the step reward
    return Rewards(**values)


def learning_warnings(grid, q, records=None, starts="fixed"):
    """The warnings of a learning run (docs/spec.md section 11.7), as lines without a prefix: no episode
    of ``records`` (None: not known) reached a goal; the greedy path of the table ``q`` fails from the
    start or, with ``starts`` "random", from a free cell that can reach a goal."""
    from sw.paths import default_max_steps, greedy_path

    out = []
    if records is not None and not any(r.last_tile == Tile.E for r in records):
        out.append("no episode reached a goal")
    limit = default_max_steps(grid)
    if starts != "random":
        path = greedy_path(grid, q, grid.start, limit)
        if path.length is None:
            out.append(f"the greedy path from {cell_name(*grid.start)} fails ({path.why()})")
        return out
    dist = shortest_lengths(grid, action_set(len(q[0])))
    cells = [c for c in grid.free_cells() if dist[c] >= 0]
    reaches = _reaches(grid, q)
    failed = [c for c in cells if not reaches[c]]
    if not cells:
        out.append("no free cell can reach a goal")
    elif failed:
        why = greedy_path(grid, q, failed[0], limit).why()
        out.append(f"the greedy path from {cell_name(*failed[0])} fails ({why}); it fails from {len(failed)} "
                   f"of the {len(cells)} free cells that can reach a goal")
    return out


def _reaches(grid, q):
    """cell -> whether the greedy path of ``q`` from it reaches ``E`` (docs/spec.md section 11.4, no step
    limit: without a loop a path is shorter than rows * cols), for every free cell, in one pass: each
    cell follows its one successor until a cell whose answer is known, an ``E``, an ``O`` or a loop."""
    from sw.model import move

    acts, policy = action_set(len(q[0])), greedy_actions(q)
    known = {}
    for cell in grid.free_cells():
        chain, seen, cur = [], set(), cell
        while cur not in known:
            tile = int(grid.tiles[cur])
            if tile in (Tile.E, Tile.O) or cur in seen:
                known[cur] = tile == Tile.E
                break
            seen.add(cur)
            chain.append(cur)
            cur = move(grid, acts, *cur, int(policy[grid.state(*cur)]))
        for c in chain:
            known[c] = known[cur]
    return known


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
