"""The pipelined learner's bitstream on real boards (docs/board.md, "The pipelined learner"): for each
board and size, ``qaccel board build --learn --learner pipelined`` at the board's default clock
(nextpnr seed 1), the design placed being UART + host link + crossing + learner. Printed, one line a
build: logic cells, block RAMs, DSPs, the clock and nextpnr's Fmax of the accelerator and of the link,
whether timing is met, and the critical path's blocks. 4 is ``thesis4x4``, any other N a random N x N
map (``random_map(N, N, default_rng(1), 0.1)``, written to ``OUT/maps/``). Written: each build's folder
``OUT/BOARD_N_A/`` (its report.json and metrics.json) and ``OUT/metrics.json`` (one entry a build).

    python bench/board_plearner.py [--boards icebreaker,ulx3s-25f] [--sizes 4,8,16,32] [--actions 4,8]
                                   [--clock-mhz F] [--out DIR]

A benchmark, not a test (tests/board/test_plearn_link.py checks the bitstream's design through the
simulated UART); each build takes several minutes.
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from qaccel.maps.generate import random_map

ROOT = Path(__file__).resolve().parents[1]


def map_file(n, out):
    """The map of size ``n``: the name ``thesis4x4``, or the path of a random map written under ``out``."""
    if n == 4:
        return "thesis4x4"
    grid = random_map(n, n, np.random.default_rng(1), 0.1)
    path = out / "maps" / f"random{n}x{n}.txt"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(grid.letters()) + "\n")
    return str(path)


def build(board, n, actions, out, clock_mhz=None):
    """One ``qaccel board build``: its report.json as a dict (plus the exit status and wall time)."""
    folder = out / f"{board}_{n}_{actions}"
    cmd = [sys.executable, "-m", "qaccel.cli", "board", "build", "--board", board, "--map", map_file(n, out),
           "--actions", str(actions), "--learn", "--learner", "pipelined", "--quiet", "-o", str(folder)]
    if clock_mhz is not None:
        cmd += ["--clock-mhz", str(clock_mhz)]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    report = folder / "report.json"
    row = json.loads(report.read_text()) if report.is_file() else {}
    row.update(board=board, size=n, actions=actions, status=proc.returncode, seconds=round(time.monotonic() - t0, 1))
    if proc.returncode and not row.get("fmax_mhz"):
        row["error"] = (proc.stderr.strip().splitlines() or ["?"])[-1]
    return row


def line(r):
    if "error" in r:
        return f"{r['board']:<11} {r['size']:>3}x{r['size']:<3} {r['actions']}  exit {r['status']}: {r['error']}"
    path = " -> ".join(r["critical_path"]["blocks"]) if r.get("critical_path") else "-"
    dsp = r["utilization"].get("ICESTORM_DSP", r["utilization"].get("MULT18X18D", {})).get("used", 0)
    return (f"{r['board']:<11} {r['size']:>3}x{r['size']:<3} {r['actions']}  {r['logic_cells']:>6,} / "
            f"{r['logic_cells_available']:,} LC  {r['brams']:>3} BRAM  {dsp} DSP  clock {r['clock_mhz']:g} MHz  "
            f"Fmax {r['fmax_mhz']:.1f}  link {r['link_fmax_mhz']:.1f}  met {'yes' if r['timing_met'] else 'NO'}  "
            f"{path}  ({r['seconds']:.0f} s)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--boards", default="icebreaker,ulx3s-25f")
    p.add_argument("--sizes", default="4,8,16,32")
    p.add_argument("--actions", default="4")
    p.add_argument("--clock-mhz", type=float, default=None, help="every build at this clock (default: the board's)")
    p.add_argument("--out", default=str(ROOT / "build" / "bench_board_plearner"))
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for board in args.boards.split(","):
        for n in map(int, args.sizes.split(",")):
            for actions in map(int, args.actions.split(",")):
                rows.append(build(board, n, actions, out, args.clock_mhz))
                print(line(rows[-1]), flush=True)
                (out / "metrics.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
