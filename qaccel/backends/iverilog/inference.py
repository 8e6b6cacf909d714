"""The ``iverilog`` and ``gate`` backends: the generated Verilog, or the OSU018-mapped
netlist with the OSU cell models, compiled and run under Icarus Verilog.

Both run the testbench of :mod:`qaccel.backends.verilog` and parse its ``RECORD`` and
``CYCLES`` lines into docs/spec.md section 5 records and a cycle count defined as in
:mod:`qaccel.backends.amaranth.inference`.
"""

import re
import tempfile
from pathlib import Path

from qaccel.errors import UserError
from qaccel.record import Record, by_agent
from qaccel.synth import synthesize
from qaccel.tools import require, run_tool
from qaccel.backends.verilog import TOP, build_top, timeout_cycles, write_verilog


def plusargs(start, run, ready_pct=100, ready_seed=1, load=False):
    """The testbench's plusargs for one run (``+random_starts=1`` with exploring starts: ``start`` is
    then the fallback cell)."""
    args = [f"+episodes={run.episodes}", f"+max_steps={run.max_steps}",
            f"+start_a={start[0]}", f"+start_b={start[1]}", f"+epsilon={run.epsilon}",
            f"+seed={run.seed}", f"+slippery={int(run.slippery)}",
            f"+ready_pct={ready_pct}", f"+ready_seed={ready_seed}",
            f"+timeout={timeout_cycles(run, ready_pct)}"]
    if run.starts == "random":
        args.append("+random_starts=1")
    return args + (["+load"] if load else [])


def record_line(parts, line, where, ecc=False):
    """The :class:`Record` of a testbench's ``RECORD episode last_tile steps reward [agent] [ecc_error]`` line
    (``parts`` its words; ``ecc``: the last word is the ``ecc_error`` mark, docs/spec.md section 10.3);
    RuntimeError when the reward bit disagrees with the tile."""
    ep, tile, steps, reward = (int(x) for x in parts[1:5])
    extra = [int(x) for x in parts[5:]]
    mark = extra.pop() if ecc and extra else 0
    rec = Record.of(ep, tile, steps, extra[0] if extra else 0, mark)
    if rec.reward != reward:
        raise RuntimeError(f"{where}: record {line.strip()!r} has reward {reward} on tile {rec.last_tile.name}")
    return rec


def parse_output(text, run, where, status=None):
    """Records and cycles from the testbench's output; RuntimeError if it is incomplete. ``status``, a
    dict, receives the ``ECC corrected detected error`` line of a design with a memory code."""
    records, cycles = [], None
    for line in text.splitlines():
        parts = line.split()
        if parts[:1] == ["RECORD"]:
            records.append(record_line(parts, line, where, run.ecc != "none"))
        elif parts[:1] == ["ECC"] and status is not None:
            status.update(zip(("corrected", "detected", "error"), (int(x) for x in parts[1:4])))
        elif parts[:1] == ["CYCLES"]:
            cycles = int(parts[1])
        elif parts[:1] == ["TIMEOUT"]:
            raise RuntimeError(f"{where}: no done before the time-out ({len(records)} of {run.episodes * run.agents} records)")
    if cycles is None:
        raise RuntimeError(f"{where}: the testbench did not finish:\n{text[-2000:]}")
    return by_agent(records), cycles


def check_port_widths(netlist, run, image=None):
    """Refuse a netlist whose counter ports are not as wide as ``run``'s counters, or (``image``
    given) whose environment words are not ``image.tile_bits`` wide, or that lacks the
    ``random_starts`` input a run with exploring starts drives (the testbench would drive the
    wrong ports and the run would go wrong)."""
    text = Path(netlist).read_text()
    if run.starts == "random" and not re.search(r"input\s+random_starts\s*;", text):
        raise UserError(f"{netlist}: no port random_starts; this run has exploring starts "
                        f"(synthesise with --starts random)")
    ports = [("episodes", run.episode_bits), ("max_steps", run.step_bits)]
    for port, bits in ports + ([("env_wr__data", image.tile_bits)] if image is not None else []):
        m = re.search(rf"input\s+\[(\d+):0\]\s+{port}\s*;", text)
        if not m or int(m.group(1)) + 1 != bits:
            found = "no such port" if not m else f"{int(m.group(1)) + 1} bits"
            raise UserError(f"{netlist}: port {port} is {found}; this run needs {bits} bits "
                            f"(synthesise with the run's counter widths)")


def run_icarus(sources, workdir, args, name):
    """Compile ``sources`` with iverilog into ``workdir`` and run the result with ``args``; return its output."""
    require("vvp")
    run_tool(["iverilog", "-g2012", "-o", f"{name}.vvp", "-s", "tb_qaccel"] + [str(s) for s in sources],
             workdir, log_path=Path(workdir) / f"{name}.compile.log")
    return run_tool(["vvp", "-n", f"{name}.vvp"] + args, workdir,
                    log_path=Path(workdir) / f"{name}.run.log").output


def simulate_iverilog(image, start, run, workdir=None, ready_pct=100, ready_seed=1, load=False, status=None):
    """Generate the Verilog for ``image`` and run it under Icarus; return ``(records, cycles)``.

    ``workdir`` keeps the files (default: a temporary folder); ``ready_pct`` makes
    the consumer stall; ``load`` writes the images through the write ports first; ``status``
    receives the ECC status (:func:`parse_output`).
    """
    with tempfile.TemporaryDirectory(prefix="qaccel-iverilog-") as tmp:
        work = Path(workdir or tmp)
        paths = write_verilog(image, run, work)
        out = run_icarus([paths["tb"].name, paths["top"].name], work,
                         plusargs(start, run, ready_pct, ready_seed, load), "rtl")
        return parse_output(out, run, "iverilog", status)


def gate_netlist(image, run, workdir, liberty=None):
    """Synthesise the accelerator for ``image``'s geometry and ``run``'s counter widths into
    ``workdir`` (:func:`qaccel.synth.synthesize`, ASIC only) and return the path of its flat
    OSU018 netlist, for :func:`simulate_gate`. Takes minutes; one netlist serves every map
    and table of the same geometry and widths."""
    return synthesize(build_top(image, run), TOP, workdir, liberty=liberty).netlist


def simulate_gate(image, start, run, netlist, workdir=None, ready_pct=100, ready_seed=1, status=None):
    """Run the OSU018-mapped netlist of the accelerator under Icarus with the OSU cell models.

    ``netlist`` is a flat mapped netlist (``asic_flat.v``, :attr:`qaccel.synth.SynthReport.netlist`,
    e.g. from :func:`gate_netlist`) built for ``image``'s geometry and ``run``'s counter
    widths. Standard cells have no initial values, so the testbench resets the
    design and writes both images through the SRAM write ports (``+load``).
    Returns ``(records, cycles)``.
    """
    cells = require("osu018-verilog")
    check_port_widths(netlist, run, image)
    with tempfile.TemporaryDirectory(prefix="qaccel-gate-") as tmp:
        work = Path(workdir or tmp)
        paths = write_verilog(image, run, work, design=False)  # the testbench and the .hex images
        out = run_icarus([paths["tb"].name, str(Path(netlist).resolve()), cells], work,
                         plusargs(start, run, ready_pct, ready_seed, load=True), "gate")
        return parse_output(out, run, "gate-level simulation", status)
