"""The ``paths`` kind (docs/spec.md section 11.4) on the ``iverilog`` and ``gate`` backends: every start
as one run of one episode, all in one simulation of the multi-run testbench
(:func:`qaccel.backends.verilog.paths_testbench`).

:func:`paths_run` is the run each start gets (one episode, epsilon 0, no slip, the start inputs);
:func:`write_starts` and :func:`parse_paths` are shared with the ``verilator`` backend, whose
harness prints the same lines.
"""

import tempfile
from dataclasses import replace
from pathlib import Path

from qaccel.backends.iverilog.inference import check_port_widths, gate_netlist, plusargs, record_line, run_icarus
from qaccel.backends.verilog import TIMESCALE, TOP, build_top, convert, design_meta, paths_testbench
from qaccel.pack import write_image
from qaccel.tools import require

#: The file of the starts, one address ``(a << col_bits) | b`` a line, as ``$readmemh`` reads it.
STARTS_HEX = "starts.hex"


def paths_run(run):
    """``run`` (a RunConfig) as each start of ``paths`` runs it: one episode of ``run.max_steps`` steps
    at most, epsilon 0, no slip, from the start inputs (docs/spec.md section 11.4)."""
    return replace(run, episodes=1, epsilon=0, slippery=False, starts="fixed")


def write_starts(image, starts, workdir):
    """Write :data:`STARTS_HEX` (``starts``, a list of (a, b) inside the grid) into ``workdir``; the
    number of runs. ValueError for a start outside the grid or more starts than memory words."""
    mm = image.memmap
    starts = [tuple(int(x) for x in cell) for cell in starts]
    bad = [cell for cell in starts if not (0 <= cell[0] < mm.rows and 0 <= cell[1] < mm.cols)]
    if bad or len(starts) > mm.depth:
        raise ValueError(f"paths: starts {bad[:3] or len(starts)} do not fit the {mm.rows}x{mm.cols} grid")
    digits = max(1, (mm.addr_bits + 3) // 4)
    (Path(workdir) / STARTS_HEX).write_text("".join(f"{mm.address(a, b):0{digits}x}\n" for a, b in starts))
    return len(starts)


def paths_args(run, n):
    """The plusargs of a ``paths`` simulation of ``n`` runs of ``run`` (:func:`paths_run`)."""
    return plusargs((0, 0), run) + [f"+runs={n}"]


def parse_paths(text, run, where, n, traced):
    """``[(record, cells), ...]`` of ``n`` runs from the ``RUN``/``STEP``/``RECORD``/``CYCLES`` lines
    (``cells`` the (a, b) of each ``STEP``, or None unless ``traced``); RuntimeError when a run is
    incomplete or has other than one record."""
    out, records, cells, done = [], None, None, False
    for line in text.splitlines():
        parts = line.split()
        if parts[:1] == ["RUN"]:
            records, cells = [], [] if traced else None
        elif parts[:1] == ["STEP"] and traced and records is not None:
            cells.append((int(parts[1]), int(parts[2])))
        elif parts[:1] == ["RECORD"] and records is not None:
            records.append(record_line(parts, line, where, run.ecc != "none"))
        elif parts[:1] == ["CYCLES"] and records is not None:
            if len(records) != 1:
                raise RuntimeError(f"{where}: run {len(out)} of paths gave {len(records)} records, expected 1")
            out.append((records[0], cells))
            records = None
        elif parts[:1] == ["TIMEOUT"]:
            raise RuntimeError(f"{where}: run {len(out)} of paths: no done before the time-out")
        elif parts[:1] == ["END"]:
            done = True
    if not done or len(out) != n:
        raise RuntimeError(f"{where}: the paths testbench finished {len(out)} of {n} runs:\n{text[-2000:]}")
    return out


def write_paths_design(image, run, workdir, trace=True, design=True):
    """Write the images, ``image.json``, ``tb_qaccel.v`` (:func:`~qaccel.backends.verilog.paths_testbench`)
    and, with ``design``, ``qaccel_top.v`` (built with the trace port when ``trace``) into ``workdir``."""
    work = Path(workdir)
    top = build_top(image, run, trace=trace)
    write_image(image, work, design_meta(top, run))
    if design:
        (work / f"{TOP}.v").write_text(TIMESCALE + convert(top))
    else:
        top._MustUse__silence = True   # built for its ports only
    (work / "tb_qaccel.v").write_text(paths_testbench(image, run, trace))


def paths_iverilog(image, run, starts, workdir=None):
    """The greedy path from every cell of ``starts`` on the generated Verilog under Icarus, one
    simulation: ``[(record, cells), ...]`` (:mod:`qaccel.backends.base`, kind ``paths``)."""
    run = paths_run(run)
    with tempfile.TemporaryDirectory(prefix="qaccel-iverilog-paths-") as tmp:
        work = Path(workdir or tmp)
        work.mkdir(parents=True, exist_ok=True)
        write_paths_design(image, run, work)
        n = write_starts(image, starts, work)
        out = run_icarus(["tb_qaccel.v", f"{TOP}.v"], work, paths_args(run, n), "paths")
        return parse_paths(out, run, "iverilog", n, traced=True)


def paths_gate(image, run, starts, netlist=None, workdir=None, liberty=None):
    """As :func:`paths_iverilog` on the OSU018 netlist (``netlist``, else synthesised first into
    ``workdir/synth`` or a temporary folder); the netlist has no trace port, so ``cells`` is None."""
    run = paths_run(run)
    cells_lib = require("osu018-verilog")
    with tempfile.TemporaryDirectory(prefix="qaccel-gate-paths-") as tmp:
        work = Path(workdir or tmp)
        work.mkdir(parents=True, exist_ok=True)
        if netlist is None:
            netlist = gate_netlist(image, run, work / "synth", liberty=liberty)
        check_port_widths(netlist, run, image)
        write_paths_design(image, run, work, trace=False, design=False)
        n = write_starts(image, starts, work)
        out = run_icarus(["tb_qaccel.v", str(Path(netlist).resolve()), cells_lib], work,
                         paths_args(run, n) + ["+load"], "gate-paths")
        return parse_paths(out, run, "gate-level simulation", n, traced=False)
