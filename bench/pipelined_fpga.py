"""The pipelined learner's FPGA figures (docs/spec.md section 9.9): where its memories go, its size and Fmax.

For each map size and device, :func:`qaccel.synth.synthesize` (FPGA only: Yosys ``synth_ice40`` /
``synth_ecp5`` and nextpnr, seed 1) runs on
:func:`qaccel.backends.amaranth.pipelined_learner.build_pipelined` of the map (4 is ``thesis4x4``,
any other N a random N x N map, ``random_map(N, N, default_rng(1), 0.1)``) with
``LearnConfig.make(10, 100, grid=grid)`` (W = 16, 4 actions). Printed, one line a run: the design's
LUT4s and flip-flops (the serial wrapper's apart when the ports need it), block RAMs used of those
available (iCE40 EBR ``SB_RAM40_4K``, ECP5 ``DP16KD``), ECP5 LUT RAM cells, where Yosys put the Q
table (``q_ram``) and the environment (``env_sram``), nextpnr's Fmax against its goal, and whether
it fits (place and route succeeded). Written: ``OUT/metrics.json`` (one entry a run) and each run's
synthesis folder ``OUT/DEVICE_N/``.

    python bench/pipelined_fpga.py [--sizes 4,8,32] [--devices ice40-up5k,ecp5-25k] [--out DIR]

A benchmark, not a test (tests/board/test_pipelined_bram.py checks the memory mapping); each run
takes one to several minutes.
"""

import argparse
import hashlib
import os
import sys
import time
from pathlib import Path

import numpy as np

from qaccel.backends.amaranth.pipelined_learner import build_pipelined
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map
from qaccel.maps.generate import random_map
from qaccel.memmap import MemMap
from qaccel.synth import FPGA_DEVICES, synthesize, write_json
from qaccel.synth.fpga import fpga_counts, memory_libmap_only, memory_mapping
from qaccel.synth.yosys import load_json, modules

ROOT = Path(__file__).resolve().parents[1]
TOP = "plearner"
MAX_SIZE = 128         # 64 x 64 and up exceed the iCE40's EBR: the place and route fails ("NO")
BRAM_CELL = {"ice40": "SB_RAM40_4K", "ecp5": "DP16KD"}
SOURCES = ("gateware/learn/pipelined.py", "gateware/learn/table_ram.py", "gateware/blocks/env_sram.py",
           "gateware/blocks/sram.py")


def sources_sha():
    """sha256 (12 hex digits) of the learner's memory-related sources: which version was measured."""
    h = hashlib.sha256()
    for path in SOURCES:
        h.update((ROOT / path).read_bytes())
    return h.hexdigest()[:12]


def where(mapped_to):
    """The kind of storage of a Yosys ``memory_libmap`` result."""
    if mapped_to == "flip-flops":
        return "flip-flops"
    if "SPRAM" in mapped_to:
        return "SPRAM"
    if "RAM4K" in mapped_to or "16KD" in mapped_to:       # $__ICE40_RAM4K_, $__DP16KD_, $__PDPW16KD_
        return "block RAM"
    return "LUT RAM" if "DPR16X4" in mapped_to or "LUTRAM" in mapped_to else mapped_to


def grid_of(n):
    return load_map("thesis4x4") if n == 4 else random_map(n, n, np.random.default_rng(1), 0.1)


def needs(grid, cfg):
    """The bits the two memories hold (addressed words, docs/spec.md section 9.9)."""
    depth = MemMap(grid.rows, grid.cols).depth
    return {"q_table_bits": depth * cfg.n_actions * cfg.q_bits, "env_bits": depth * 2}


def _placed(f, dev, outdir):
    """The metrics of a run that placed and routed (an :class:`qaccel.synth.fpga.FpgaReport`)."""
    ram = "ICESTORM_RAM" if dev.family == "ice40" else "DP16KD"
    util = load_json(os.path.join(outdir, f.files.nextpnr_report)).get("utilization", {})
    return {"fits": True, "luts": f.luts_design, "luts_total": f.luts, "ffs": f.ffs_design, "ffs_total": f.ffs,
            "wrapper_ffs": f.wrapper_ffs, "brams": f.brams,
            "brams_available": util.get(ram, {}).get("available"),
            "bram_cells": f.yosys_cells.get(BRAM_CELL[dev.family], 0), "lutram": f.lutram, "dsp": f.dsp,
            "logic_cells": f.logic_cells, "logic_cells_available": f.logic_cells_available,
            "fmax_mhz": f.fmax_mhz, "io": "serial" if f.io_mode.startswith("serial") else "direct",
            "memories": {m.memory.rsplit(".", 2)[-2]: m.mapped_to for m in f.memories},
            "yosys_seconds": f.seconds.yosys, "nextpnr_seconds": f.seconds.nextpnr}


def _unplaced(outdir, dev, device, err):
    """The metrics of a run whose place and route failed, from Yosys's own files in ``outdir``."""
    name = device.replace("-", "_")
    stat = modules(load_json(os.path.join(outdir, f"{name}_stat.json"))).get(TOP, {})
    by_type = stat.get("num_cells_by_type", {})
    luts, ffs = fpga_counts(dev.family, by_type)
    hier = os.path.join(outdir, f"{name}_stat_hier.json")
    core = modules(load_json(hier)).get(f"{TOP}.core", {}).get("num_cells_by_type") if os.path.exists(hier) else None
    luts_d, ffs_d = fpga_counts(dev.family, core) if core else (luts, ffs)
    return {"fits": False, "error": str(err).splitlines()[0], "luts": luts_d, "luts_total": luts, "ffs": ffs_d,
            "ffs_total": ffs, "wrapper_ffs": ffs - ffs_d, "bram_cells": by_type.get(BRAM_CELL[dev.family], 0),
            "lutram": by_type.get("TRELLIS_DPR16X4", 0), "fmax_mhz": None,
            "memories": {m.memory.rsplit(".", 2)[-2]: m.mapped_to
                         for m in memory_mapping(os.path.join(outdir, f"{name}.log"))}}


def run_one(n, device, out):
    """Synthesise the learner of the N x N map for ``device`` in ``out/DEVICE_N``: its metrics."""
    grid = grid_of(n)
    cfg = LearnConfig.make(10, 100, grid=grid)
    dev = FPGA_DEVICES[device]
    outdir = out / f"{device}_{n}"
    t0, sha = time.monotonic(), sources_sha()
    try:
        rep = synthesize(build_pipelined(grid, cfg), TOP, outdir, fpga=device, asic=False)
        row = _placed(rep.fpga[0], dev, outdir)
    except UserError as err:
        if not (outdir / f"{device.replace('-', '_')}_stat.json").exists():
            raise
        row = _unplaced(str(outdir), dev, device, err)
    row["where"] = {k: where(v) for k, v in row["memories"].items()}
    check = memory_libmap_only(build_pipelined(grid, cfg), TOP, str(outdir), device)
    row["soft_logic"] = {m.rsplit(".", 2)[-2]: e for m, e in check.emulation.items()}
    row["sources_sha256"] = sha if sha == sources_sha() else f"{sha} (changed during the run)"
    return {"map": "thesis4x4" if n == 4 else f"random{n}x{n}", "rows": n, "cols": n, "device": device,
            "q_bits": cfg.q_bits, "n_actions": cfg.n_actions, **needs(grid, cfg), **row,
            "target_mhz": dev.target_mhz, "seconds": round(time.monotonic() - t0, 1)}


SOFT = {"read-first behavior": "RF", "init value": "I", "data register": "R"}


def soft(emulated):
    """Short form of what Yosys emulates around a block RAM: RF read-first, T transparency, I init value,
    R data register; ``-`` nothing."""
    return "+".join(SOFT.get(e, "T" if e.startswith("transparency") else e) for e in emulated) or "-"


def line(r):
    brams = f"{r.get('brams', r['bram_cells'])}/{r.get('brams_available') or '?'}"
    fmax = "-" if r["fmax_mhz"] is None else f"{r['fmax_mhz']:.1f}/{r['target_mhz']:g}"
    lc = f"{r['logic_cells']}/{r['logic_cells_available']}" if r["fits"] else "-"
    mem = [f"{r['where'].get(k, '?')} ({soft(r['soft_logic'].get(k, []))})" for k in ("q_ram", "env_sram")]
    return (f"{r['rows']:>2}x{r['cols']:<2} {r['device']:<11} {r['luts']:>6} {r['ffs']:>6} "
            f"{r.get('wrapper_ffs', 0):>5} {brams:>6} {r['lutram']:>6} {r.get('dsp', 0):>3} {lc:>11} {fmax:>10}  {mem[0]:<17} {mem[1]:<15} "
            f"{'yes' if r['fits'] else 'NO: ' + r['error'][:60]}")


HEADER = ("size  device        LUT4s    FFs  wrap  BRAMs LUTRAM DSP logic/avail  Fmax/goal  Q table (soft)    "
          "env (soft)      fits")


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="4,8,32", help="map sizes N (N x N), comma separated; 4 is thesis4x4")
    p.add_argument("--devices", default="ice40-up5k,ecp5-25k", help="FPGA devices, comma separated")
    p.add_argument("--out", default=str(ROOT / "build" / "bench_pipelined_fpga"), help="output folder")
    args = p.parse_args(argv)
    try:
        args.sizes = [int(s) for s in args.sizes.split(",")]
    except ValueError:
        p.error(f"--sizes {args.sizes!r}: expected integers separated by commas")
    if any(not 2 <= n <= MAX_SIZE for n in args.sizes):
        p.error(f"--sizes {args.sizes}: each size from 2 to {MAX_SIZE}")
    args.devices = args.devices.split(",")
    bad = [d for d in args.devices if d not in FPGA_DEVICES]
    if bad:
        p.error(f"--devices {bad[0]!r}: choose from {', '.join(FPGA_DEVICES)}")
    return args


def main(argv=None):
    args = parse(argv)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        print(f"--out {out}: cannot create it ({err.strerror})", file=sys.stderr)
        return 2
    rows = []
    print(HEADER, flush=True)
    for n in args.sizes:
        for device in args.devices:
            rows.append(run_one(n, device, out))
            print(line(rows[-1]), flush=True)
            write_json(rows, str(out / "metrics.json"))
    print("soft: the logic Yosys adds around a block RAM (RF read-first, T transparency, I init value, "
          "R data register; - none)")
    print(f"written: {out / 'metrics.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
