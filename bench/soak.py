"""Soak: a run of 1,048,575 (2^20 - 1) slippery episodes on the Verilator backend, record for record
against the model (docs/spec.md section 10.5), and the time each part takes.

The thesis Fig 3.9 table on thesis4x4, step limit 100, epsilon 0.05, seed 2022, counters of the
minimal width (a 20-bit episode counter holds 2^20 - 1). Timed: the Verilator build (cached after
the first run), the harness's own loop from start to done (``SECONDS``), the whole process with
its output, reading the records back in Python, and the model on the same run.

    python bench/soak.py [--episodes N] [--arch thesis|pipelined] [--ecc none|parity|secded] [--cache DIR]

A benchmark, not a test: it asserts that the records equal the model's; tests/flow/test_soak.py runs
the CI version (32,767 episodes) and the counters' boundaries.
"""

import argparse
import tempfile
import time
from pathlib import Path

from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import RUN_LATENCY, RunConfig, bits_for
from qaccel.backends.verilator.inference import harness
from qaccel.backends.iverilog.inference import parse_output, plusargs
from qaccel.runs.inference import first_difference
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tools import run_tool
from qaccel.backends.verilator.build import build
from qaccel.backends.verilog import write_verilog
from sw.model import run as model_run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2 ** 20 - 1)
    ap.add_argument("--arch", default="thesis", choices=("thesis", "pipelined"))
    ap.add_argument("--ecc", default="none", choices=("none", "parity", "secded"))
    ap.add_argument("--cache", help="Verilator build cache (default build/verilator-cache)")
    args = ap.parse_args()

    grid = load_map("thesis4x4")
    q = from_gymnasium(FIG_3_9_GYM)
    image = pack(grid, q)
    run = RunConfig.make(args.episodes, 100, epsilon=3277, seed=2022, slippery=True,
                         episode_bits=bits_for(args.episodes), arch=args.arch, ecc=args.ecc)
    with tempfile.TemporaryDirectory(prefix="qaccel-soak-") as tmp:
        work = Path(tmp)
        paths = write_verilog(image, run, work)
        t0 = time.perf_counter()
        exe = build(paths["top"].read_text(), harness(image, run), "qaccel_top", args.cache)
        t_build = time.perf_counter() - t0
        proc = run_tool([str(exe.binary)] + plusargs(grid.start, run), work, log_path=work / "soak.log")
        t0 = time.perf_counter()
        status = {}
        records, cycles = parse_output(proc.output, run, "verilator soak", status)
        t_parse = time.perf_counter() - t0
    loop = float(next(line.split()[1] for line in proc.output.splitlines() if line.startswith("SECONDS ")))
    t0 = time.perf_counter()
    want = model_run(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery)
    t_model = time.perf_counter() - t0
    diff = first_difference(records, want)
    steps = sum(r.steps for r in records)
    print(f"soak: thesis4x4, Fig 3.9 table, {run.episodes:,} slippery episodes (epsilon {run.epsilon}/65536), "
          f"{args.arch} top, ecc {args.ecc}, {run.episode_bits}-bit episode / {run.step_bits}-bit step counters")
    print(f"  records equal the model: {'yes' if diff is None else 'NO: ' + diff}")
    print(f"  {steps:,} steps, {cycles:,} cycles (steps + {cycles - steps}; expected + {RUN_LATENCY[args.arch]}), "
          f"success {sum(r.reward for r in records) / len(records):.4f}" + (f", ECC {status}" if status else ""))
    print(f"  Verilator build: {'cached' if not exe.compiled else f'{exe.seconds:.1f} s'} ({t_build:.1f} s here)")
    print(f"  Verilator run: {loop:.2f} s in the harness loop ({cycles / loop / 1e6:.1f} M cycles/s), "
          f"{proc.seconds:.2f} s the process with its output")
    print(f"  reading {len(records):,} records back: {t_parse:.2f} s; the Python model on the same run: {t_model:.1f} s")
    if diff is not None or cycles != steps + RUN_LATENCY[args.arch]:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
