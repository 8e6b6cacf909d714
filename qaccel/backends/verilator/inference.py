"""The ``verilator`` backend of ``qaccel sim``: the accelerator's generated Verilog compiled by Verilator.

:func:`harness` is a C++ ``main`` that drives :class:`gateware.tops.thesis.QAccelerator`
exactly as the Icarus testbench of :mod:`qaccel.backends.verilog` does -- the same
plusargs (:func:`qaccel.backends.iverilog.inference.plusargs`), the same reset, ``+load``
through the write ports, start, and the same consumer (``+ready_pct`` /
``+ready_seed`` xorshift) -- and prints the same ``RECORD``, ``CYCLES`` and
``END`` (or ``TIMEOUT``) lines, so :func:`qaccel.backends.iverilog.inference.parse_output` reads
them and ``cycles`` is the same number (docs/spec.md section 8.2). It also
prints ``SECONDS s``, the wall time of the run from start to done.

One executable per design (:func:`qaccel.backends.verilator.build.build` caches it): a run
with ``load=False`` compiles the image's own ``qaccel_top.v`` (memories inline,
like the ``iverilog`` backend), so each table is a design; ``load=True``
compiles the accelerator of the image's geometry with no memory contents and
writes ``env.hex`` and ``policy.hex`` through the write ports, so one
executable serves every map and table of the same size, action set, value
width and counter widths (and walls). A run with exploring starts (docs/spec.md section 11.2) builds
the design with its ``random_starts`` input, which the harness drives from ``+random_starts``.
"""

import functools
import tempfile
from pathlib import Path
from string import Template

from gateware import top_class

from qaccel.backends.tops import check_top
from qaccel.record import field_slices
from qaccel.backends.iverilog.inference import parse_output, plusargs
from qaccel.backends.verilator.build import (HARNESS_LIB, HARNESS_MAIN_END, HARNESS_MAIN_OPENING, HARNESS_RECORD_OR_TIMEOUT, HARNESS_START_LOOP, build, cpp_name, mask, model_includes)
from qaccel.backends.verilator.build import run as run_binary
from qaccel.backends.verilog import TOP, convert, write_verilog
from qaccel.tiles import WALL_TILE_BITS

#: The harness's reset and ``+load`` (a ``string.Template`` fragment: ``${depth}`` and the write ports'
#: C++ names ``${env_en}`` .. ``${pol_data}``): three cycles of reset, then both images through the
#: write ports, one address a cycle, as the Icarus testbench does.
HARNESS_RESET_AND_LOAD = r"""  top->eval();
  for (int i = 0; i < 3; ++i) tick();
  top->rst = 0;
  if (qh::flag("load")) {
    std::vector<std::string> env = qh::readmemh("env.hex", ${depth}), pol = qh::readmemh("policy.hex", ${depth});
    for (int i = 0; i < ${depth}; ++i) {
      tick();
      top->${env_en} = 1;
      top->${env_addr} = i;
      qh::set_hex(top->${env_data}, env[i]);
      top->${pol_en} = 1;
      top->${pol_addr} = i;
      qh::set_hex(top->${pol_data}, pol[i]);
    }
    tick();
    top->${env_en} = 0;
    top->${pol_en} = 0;
  }
"""

_MAIN = Template(HARNESS_MAIN_OPENING + r"""  top->episodes = qh::arg("episodes", 1) & ${m_episodes};
  top->max_steps = qh::arg("max_steps", 1) & ${m_steps};
  top->start_a = qh::arg("start_a", 0) & ${m_row};
  top->start_b = qh::arg("start_b", 0) & ${m_col};
  top->epsilon = qh::arg("epsilon", 0) & 0xffff;
  top->seed = qh::arg("seed", 1) & 0xffffffffULL;
  top->slippery = qh::arg("slippery", 0) & 1;
${random_starts}  top->start = 0;
  top->${ready} = 1;
  const int32_t ready_pct = static_cast<int32_t>(qh::arg("ready_pct", 100));
  uint32_t rnd = static_cast<uint32_t>(qh::arg("ready_seed", 1));
  const uint64_t timeout = qh::arg("timeout", 1000000);
""" + HARNESS_RESET_AND_LOAD + HARNESS_START_LOOP + r"""${ecc_print}
      std::printf("CYCLES %llu\nSECONDS %.6f\nEND\n", static_cast<unsigned long long>(cycle), s);
      break;
    }
""" + HARNESS_RECORD_OR_TIMEOUT + r"""    tick();
    if (ready_pct < 100) {
      rnd = qh::xorshift(rnd);
      top->${ready} = (rnd & 0x7fffffffU) % 100U < static_cast<uint32_t>(ready_pct);
    }
  }
""" + HARNESS_MAIN_END)


#: The harness line that drives a design's ``random_starts`` input (exploring starts, docs/spec.md 11.2).
RANDOM_STARTS = '  top->random_starts = qh::arg("random_starts", 0) & 1;\n'


def record_print(run):
    """The harness's ``RECORD`` format, its C++ arguments and the ``ECC`` line (docs/spec.md section 10.3)
    for ``run``'s counter widths, agents and code (``run`` a RunConfig, or a LearnConfig: one agent)."""
    ecc = run.ecc != "none"
    agent_bits = 1 if getattr(run, "agents", 1) == 2 else 0
    f = field_slices(run.episode_bits, run.step_bits, agent_bits, ecc)
    payload = cpp_name("results__payload")
    names = (("episode", "last_tile", "steps", "reward") + (("agent",) if agent_bits else ())
             + (("ecc_error",) if ecc else ()))
    fields = ", ".join(f"static_cast<unsigned long long>(qh::bits(top->{payload}, {f[k][0]}, {f[k][1]}))"
                       for k in names)
    ecc_print = ('\n      std::printf("ECC %u %u %u\\n", static_cast<unsigned>(top->ecc_corrected), '
                 'static_cast<unsigned>(top->ecc_detected), static_cast<unsigned>(top->ecc_error));' if ecc else "")
    return " ".join(["RECORD"] + ["%llu"] * len(names)), fields, ecc_print


#: The harness's names of the ports it drives: template field -> Verilog port.
PORT_NAMES = (("ready", "results__ready"), ("valid", "results__valid"), ("env_en", "env_wr__en"),
              ("env_addr", "env_wr__addr"), ("env_data", "env_wr__data"), ("pol_en", "policy_wr__en"),
              ("pol_addr", "policy_wr__addr"), ("pol_data", "policy_wr__data"))


def harness(image, run):
    """C++ text of the harness for the accelerator of ``image``'s geometry with ``run``'s counter widths."""
    mm = image.memmap
    record_fmt, fields, ecc_print = record_print(run)
    names = {k: cpp_name(p) for k, p in PORT_NAMES}
    body = _MAIN.substitute(top=TOP, includes=model_includes(TOP), depth=mm.depth, m_episodes=mask(run.episode_bits),
                            m_steps=mask(run.step_bits), m_row=mask(mm.row_bits), m_col=mask(mm.col_bits),
                            fields=fields, record_fmt=record_fmt, ecc_print=ecc_print,
                            random_starts=RANDOM_STARTS if run.starts == "random" else "", **names)
    return f"// Verilator harness for {TOP}: generated by qaccel.backends.verilator.inference.\n{HARNESS_LIB}{body}"


@functools.lru_cache(maxsize=16)
def blank_design(rows, cols, n_actions, value_bits, episode_bits, step_bits, arch="thesis", agents=1, ecc="none",
                 walls=False, random_starts=False, trace=False):
    """Verilog of the accelerator of this geometry, these widths, ``arch``, ``agents`` and ``ecc`` with no
    memory contents; ``walls``, ``random_starts`` and ``trace`` as for the top (docs/spec.md section 11)."""
    check_top(arch, agents, walls, random_starts)
    options = {} if ecc == "none" else {"ecc": ecc}
    options.update({k: True for k, on in (("walls", walls), ("random_starts", random_starts)) if on})
    return convert(top_class(arch, agents)(rows, cols, n_actions, value_bits, episode_bits=episode_bits,
                                           step_bits=step_bits, trace=trace, **options))


def simulate_verilator(image, start, run, workdir=None, ready_pct=100, ready_seed=1, load=False, cache=None,
                       status=None):
    """Run the accelerator of ``image`` compiled by Verilator; return ``(records, cycles)``.

    ``workdir`` keeps the run's files (default: a temporary folder); ``ready_pct``
    and ``ready_seed`` make the consumer stall as in the Icarus testbench;
    ``load`` writes the images through the write ports first and compiles a
    design shared by every image of this geometry (module docstring);
    ``cache`` is the root of the cached builds (:func:`qaccel.backends.verilator.build.cache_root`); ``status``
    receives the ECC status (:func:`qaccel.backends.iverilog.inference.parse_output`).
    """
    with tempfile.TemporaryDirectory(prefix="qaccel-verilator-") as tmp:
        work = Path(workdir or tmp)
        paths = write_verilog(image, run, work, design=not load)
        mm = image.memmap
        verilog = (blank_design(mm.rows, mm.cols, image.n_actions, image.value_bits, run.episode_bits,
                                run.step_bits, run.arch, run.agents, run.ecc, image.tile_bits == WALL_TILE_BITS,
                                run.starts == "random") if load else paths["top"].read_text())
        exe = build(verilog, harness(image, run), TOP, cache)
        out = run_binary(exe.binary, plusargs(start, run, ready_pct, ready_seed, load), work, "verilator")
        return parse_output(out, run, "verilator", status)
