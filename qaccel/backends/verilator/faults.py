"""The runs of a fault campaign (docs/spec.md section 10.4): many runs of one accelerator, each with
at most one upset flipped into a stored memory word from the simulator.

The design under test is the normal design (:func:`qaccel.backends.verilog.build_top`): no injection port.

- :func:`runs_amaranth`: one ``amaranth.sim`` simulation runs every upset in turn; the word is flipped
  through the memory's ``data`` (``ctx.set``) at the start of its cycle and restored after the run.
- :func:`runs_verilator`: the generated Verilog with the two SRAM arrays marked
  ``/*verilator public_flat_rw*/`` (:func:`mark_memories`: a comment, the logic is untouched),
  compiled once (cached like every Verilator build) with :func:`harness`, a C++ ``main`` that reads
  the upsets from ``upsets.txt`` and runs them back to back, flipping the array element from C++.

Both take the upsets as :class:`Upset` objects and return, per upset, ``(records, status)``: the
records taken from the result stream (marks included) and the ``ecc_*`` outputs at ``done``
(``{"corrected", "detected", "error"}``, zeros for a design without a code).
"""

import re
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from string import Template

from amaranth.lib import data
from amaranth.sim import Simulator

from qaccel.backends.amaranth.inference import CLOCK_PERIOD, build, run_job
from qaccel.backends.verilator.inference import record_print
from qaccel.backends.icarus.inference import record_line
from qaccel.backends.verilator.build import (HARNESS_LIB, HARNESS_MAIN_END, HARNESS_MAIN_OPENING, build as verilator_build, cpp_name, mask, model_includes)
from qaccel.backends.verilator.build import run as run_binary
from qaccel.backends.verilog import TOP, build_top, convert

#: The memories of the inference tops a campaign can hit: name -> submodule (docs/spec.md section 10.4).
MEMORIES = {"env": "env_sram", "policy": "action_sram"}


@dataclass(frozen=True)
class Upset:
    """One run of a campaign: its PRNG ``seed`` and, unless it is a control run (``memory`` None),
    the stored word ``address`` of ``memory`` XORed with ``flips`` at the start of ``cycle``."""

    seed: int
    cycle: int = 0
    memory: str = None
    address: int = 0
    flips: int = 0


def _zero_status():
    return {"corrected": 0, "detected": 0, "error": 0}


def flip_word(ctx, memory, address, flips):
    """XOR the stored word ``address`` of the ``lib.memory.Memory`` ``memory`` with ``flips`` from an
    ``amaranth.sim`` testbench (a word of a layout, such as a Q row of several entries, as its bits)."""
    row = memory.data[address]
    value = ctx.get(row)
    if isinstance(memory.shape, data.Layout):
        ctx.set(row, data.Const(memory.shape, value.as_value().value ^ flips))
    else:
        ctx.set(row, value ^ flips)


def runs_amaranth(image, start, run, upsets):
    """Every upset of ``upsets`` on one simulated accelerator (``run`` with each upset's seed)."""
    dut = build(image, run.episode_bits, run.step_bits, trace=False, arch=run.arch, ecc=run.ecc)
    out = []

    async def bench(ctx):
        for u in upsets:
            mem = None if u.memory is None else dut.instances[MEMORIES[u.memory]].memory

            def flip(ctx, cycle, u=u, mem=mem):
                if mem is not None and cycle == u.cycle:
                    flip_word(ctx, mem, u.address, u.flips)
            status = {}
            records, cycles = await run_job(ctx, dut, start, replace(run, seed=u.seed), status=status,
                                            before_cycle=flip)
            if mem is not None:
                if cycles <= u.cycle:
                    raise RuntimeError(f"upset at cycle {u.cycle} of a run of {cycles} cycles")
                flip_word(ctx, mem, u.address, u.flips)      # restore the word for the next run
            out.append((records, status or _zero_status()))

    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    sim.add_testbench(bench)
    sim.run()
    return out


def mark_memories(verilog):
    """``verilog`` with the two SRAM arrays (``reg [..] mem [..];``) marked readable and writable from
    Verilator's C++ (``/*verilator public_flat_rw*/``); nothing else changes."""
    text, n = re.subn(r"(\n\s*reg \[\d+:0\] mem \[\d+:0\]);", r"\1 /*verilator public_flat_rw*/;", verilog)
    if n != len(MEMORIES):
        raise RuntimeError(f"fault campaign: found {n} memory arrays in the Verilog, expected {len(MEMORIES)}")
    return text


_MAIN = Template(HARNESS_MAIN_OPENING + r"""  auto& env = top->rootp->${top}__DOT__env_sram__DOT__mem;
  auto& pol = top->rootp->${top}__DOT__action_sram__DOT__mem;
  auto flip = [&](int memory, uint64_t addr, uint64_t flips) {
    if (memory == 0) env[addr] ^= static_cast<std::remove_reference_t<decltype(env[0])>>(flips);
    if (memory == 1) pol[addr] ^= static_cast<std::remove_reference_t<decltype(pol[0])>>(flips);
  };
  top->episodes = qh::arg("episodes", 1) & ${m_episodes};
  top->max_steps = qh::arg("max_steps", 1) & ${m_steps};
  top->start_a = qh::arg("start_a", 0) & ${m_row};
  top->start_b = qh::arg("start_b", 0) & ${m_col};
  top->epsilon = qh::arg("epsilon", 0) & 0xffff;
  top->slippery = qh::arg("slippery", 0) & 1;
  top->start = 0;
  top->${ready} = 1;
  top->eval();
  for (int i = 0; i < 3; ++i) tick();
  top->rst = 0;
  std::FILE* f = std::fopen("upsets.txt", "r");
  if (!f) {
    std::printf("ERROR cannot read upsets.txt\n");
    return 2;
  }
  unsigned long long seed, at, addr, flips;
  int memory;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::fscanf(f, "%llu %llu %d %llu %llu", &seed, &at, &memory, &addr, &flips) == 5) {
    top->seed = seed & 0xffffffffULL;
    tick();
    top->start = 1;  // cycle 0
    uint64_t cycle = 0;
    if (at == 0) flip(memory, addr, flips);
    tick();
    top->start = 0;
    std::printf("RUN\n");
    for (;;) {
      ++cycle;  // the outputs seen here are those of cycle `cycle`
      if (top->done) {${ecc_print}
        std::printf("CYCLES %llu\n", static_cast<unsigned long long>(cycle));
        break;
      }
      if (top->${valid}) std::printf("${record_fmt}\n", ${fields});
      if (cycle == at) flip(memory, addr, flips);
      tick();
    }
    flip(memory, addr, flips);  // restore the word
  }
  std::printf("SECONDS %.6f\nEND\n", qh::seconds_since(t0));
""" + HARNESS_MAIN_END)


def harness(image, run):
    """C++ text of the campaign's harness for ``image``'s geometry and ``run``'s widths and code (an
    always-ready consumer; the run's numbers as plusargs, the seeds and upsets from ``upsets.txt``)."""
    mm = image.memmap
    record_fmt, fields, ecc_print = record_print(run)
    body = _MAIN.substitute(top=TOP, includes=model_includes(TOP), m_episodes=mask(run.episode_bits),
                            m_steps=mask(run.step_bits), m_row=mask(mm.row_bits), m_col=mask(mm.col_bits),
                            ready=cpp_name("results__ready"), valid=cpp_name("results__valid"),
                            record_fmt=record_fmt, fields=fields, ecc_print=ecc_print.replace("\n", "\n    "))
    return (f"// Fault-campaign harness for {TOP}: generated by qaccel.backends.verilator.faults.\n"
            f"#include <type_traits>\n{HARNESS_LIB}{body}")


def parse_runs(text, count, ecc=False):
    """The ``(records, status)`` of each ``RUN`` block of the harness's output (``ecc``: its records carry
    the mark)."""
    out = []
    for block in text.split("RUN\n")[1:]:
        records, status = [], _zero_status()
        for line in block.splitlines():
            parts = line.split()
            if parts[:1] == ["RECORD"]:
                records.append(record_line(parts, line, "verilator fault campaign", ecc))
            elif parts[:1] == ["ECC"]:
                status = dict(zip(("corrected", "detected", "error"), (int(x) for x in parts[1:4])))
        out.append((records, status))
    if len(out) != count or "\nEND" not in text:
        raise RuntimeError(f"verilator fault campaign: {len(out)} of {count} runs finished:\n{text[-2000:]}")
    return out


def runs_verilator(image, start, run, upsets, workdir=None, cache=None):
    """Every upset of ``upsets`` on the Verilator-compiled accelerator, in one process; returns
    ``(results, seconds)``: the per-upset ``(records, status)`` and the harness's own run time."""
    with tempfile.TemporaryDirectory(prefix="qaccel-faults-") as tmp:
        work = Path(workdir or tmp)
        work.mkdir(parents=True, exist_ok=True)
        exe = verilator_build(mark_memories(convert(build_top(image, run))), harness(image, run), TOP, cache)
        lines = [f"{u.seed} {u.cycle} {-1 if u.memory is None else list(MEMORIES).index(u.memory)} "
                 f"{u.address} {u.flips}" for u in upsets]
        (work / "upsets.txt").write_text("\n".join(lines) + "\n")
        args = [f"+episodes={run.episodes}", f"+max_steps={run.max_steps}", f"+start_a={start[0]}",
                f"+start_b={start[1]}", f"+epsilon={run.epsilon}", f"+slippery={int(run.slippery)}"]
        out = run_binary(exe.binary, args, work, "faults")
        seconds = float(next(line.split()[1] for line in out.splitlines() if line.startswith("SECONDS ")))
        return parse_runs(out, len(upsets), run.ecc != "none"), seconds
