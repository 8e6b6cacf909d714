"""Soak: a run of 1,048,575 (2^20 - 1) slippery episodes on the Verilator backend, record for record
against the model (docs/spec.md section 10.5), and the time each part takes.

The thesis Fig 3.9 table on thesis4x4, step limit 100, epsilon 0.05, seed 2022, counters of the
minimal width (a 20-bit episode counter holds 2^20 - 1). Timed: the Verilator build (cached after
the first run), the harness's own loop from start to done (``SECONDS``), the whole process with
its output, reading the records back in Python, and the model on the same run.

    python bench/soak.py [--episodes N] [--arch thesis|pipelined] [--ecc MODE[,MODE...]] [--cache DIR]
                         [--scheduler ADDRESS]

The model's run and the Verilator run of each code of ``--ecc`` (none, parity, secded; a comma list)
are tasks of :func:`qaccel.runs.executor.run_tasks`, running at the same time (a local Dask cluster,
one worker per task up to the cores, or the cluster of ``--scheduler``): the model is the long part
(minutes; its run is one PRNG stream, so it is not split), and one model run checks every code, whose
fault-free records are the model's. The records come back as integer arrays (Python objects of a
million records take seconds to pickle each way).

A benchmark, not a test: it asserts that the records equal the model's; tests/flow/test_soak.py runs
the CI version (32,767 episodes) and the counters' boundaries.
"""

import argparse
import tempfile
import time
from dataclasses import fields
from operator import attrgetter
from pathlib import Path

import numpy as np

from qaccel import ecc as code
from qaccel.commands.scheduler import add_scheduler
from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.record import Record
from qaccel.runconfig import RUN_LATENCY, RunConfig, bits_for
from qaccel.backends.verilator.inference import harness
from qaccel.backends.iverilog.inference import parse_output, plusargs
from qaccel.runs.executor import run_tasks
from qaccel.runs.inference import first_difference
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tiles import Tile
from qaccel.tools import run_tool
from qaccel.backends.verilator.build import build, cache_root
from qaccel.backends.verilog import write_verilog
from sw.model import run as model_run


#: The fields of a :class:`~qaccel.record.Record`, the columns of :func:`as_array`.
FIELDS = tuple(f.name for f in fields(Record))


def as_array(records):
    """``records`` as an int64 array, one row per record and a column per :data:`FIELDS`."""
    get = attrgetter(*FIELDS)
    return np.array([get(r) for r in records], dtype=np.int64).reshape(len(records), len(FIELDS))


def from_array(rows):
    """The :class:`~qaccel.record.Record` list of :func:`as_array`'s ``rows``."""
    tile = FIELDS.index("last_tile")
    return [Record(*(Tile(v) if k == tile else v for k, v in enumerate(row))) for row in rows.tolist()]


def soak_part(part):
    """One task: ``("model", run)`` or ``("verilator", run, cache)`` on thesis4x4 with the Fig 3.9 table.
    The model's: ``{"records", "seconds"}``; Verilator's: its records, cycles, ECC status and timings."""
    kind, run = part[:2]
    grid = load_map("thesis4x4")
    q = from_gymnasium(FIG_3_9_GYM)
    if kind == "model":
        t0 = time.perf_counter()
        want = model_run(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery)
        return {"records": as_array(want), "seconds": time.perf_counter() - t0}
    image = pack(grid, q)
    with tempfile.TemporaryDirectory(prefix="qaccel-soak-") as tmp:
        work = Path(tmp)
        paths = write_verilog(image, run, work)
        t0 = time.perf_counter()
        exe = build(paths["top"].read_text(), harness(image, run), "qaccel_top", part[2])
        t_build = time.perf_counter() - t0
        proc = run_tool([str(exe.binary)] + plusargs(grid.start, run), work, log_path=work / "soak.log")
        t0 = time.perf_counter()
        status = {}
        records, cycles = parse_output(proc.output, run, "verilator soak", status)
        t_parse = time.perf_counter() - t0
    loop = float(next(line.split()[1] for line in proc.output.splitlines() if line.startswith("SECONDS ")))
    return {"records": as_array(records), "cycles": cycles, "status": status, "loop": loop,
            "process": proc.seconds, "build": t_build, "compiled": exe.compiled, "compile": exe.seconds,
            "parse": t_parse}


def ecc_list(text):
    """``--ecc``: a comma list of memory codes (each once, in the order given)."""
    modes = list(dict.fromkeys(m.strip() for m in text.split(",") if m.strip()))
    bad = [m for m in modes if m not in code.MODES]
    if bad or not modes:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a comma list of {', '.join(code.MODES)}")
    return modes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2 ** 20 - 1)
    ap.add_argument("--arch", default="thesis", choices=("thesis", "pipelined"))
    ap.add_argument("--ecc", type=ecc_list, default=["none"], metavar="MODE[,MODE...]",
                    help=f"memory codes to soak, each a Verilator run beside the one model run ({', '.join(code.MODES)}; "
                         "default none)")
    ap.add_argument("--cache", help="Verilator build cache (default build/verilator-cache)")
    add_scheduler(ap)
    args = ap.parse_args()

    runs = [RunConfig.make(args.episodes, 100, epsilon=3277, seed=2022, slippery=True,
                           episode_bits=bits_for(args.episodes), arch=args.arch, ecc=mode) for mode in args.ecc]
    cache = cache_root(args.cache)    # absolute: the same folder for every worker
    model, *hardware = run_tasks(soak_part, [("model", runs[0])] + [("verilator", r, cache) for r in runs],
                                 scheduler=args.scheduler, label="soak")
    run = runs[0]
    print(f"soak: thesis4x4, Fig 3.9 table, {run.episodes:,} slippery episodes (epsilon {run.epsilon}/65536), "
          f"{args.arch} top, {run.episode_bits}-bit episode / {run.step_bits}-bit step counters; "
          f"the Python model on the same run: {model['seconds']:.1f} s")
    failed = False
    for mode, hw in zip(args.ecc, hardware):
        got, want = hw["records"], model["records"]
        diff = None if np.array_equal(got, want) else first_difference(from_array(got), from_array(want))
        cycles, steps = hw["cycles"], int(got[:, FIELDS.index("steps")].sum())
        status, loop = hw["status"], hw["loop"]
        print(f"  ecc {mode}: records equal the model: {'yes' if diff is None else 'NO: ' + diff}")
        print(f"    {steps:,} steps, {cycles:,} cycles (steps + {cycles - steps}; expected + {RUN_LATENCY[args.arch]}), "
              f"success {got[:, FIELDS.index('reward')].mean():.4f}" + (f", ECC {status}" if status else ""))
        compiled = f"{hw['compile']:.1f} s" if hw["compiled"] else "cached"
        print(f"    Verilator build: {compiled} ({hw['build']:.1f} s here)")
        print(f"    Verilator run: {loop:.2f} s in the harness loop ({cycles / loop / 1e6:.1f} M cycles/s), "
              f"{hw['process']:.2f} s the process with its output; reading {len(got):,} records back: "
              f"{hw['parse']:.2f} s")
        failed |= diff is not None or cycles != steps + RUN_LATENCY[args.arch]
    if failed:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
