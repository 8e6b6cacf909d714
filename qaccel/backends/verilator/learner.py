"""The ``verilator`` learning backend: the learner's generated Verilog compiled by Verilator.

:func:`harness` is a C++ ``main`` that drives :class:`gateware.learn.learner.QLearner`
exactly as the Icarus testbench of :mod:`qaccel.backends.iverilog.learner` does -- the same
plusargs (:func:`qaccel.backends.iverilog.learner.plusargs`), reset, ``+load`` of
``env.hex`` and ``q.hex`` through the host write ports, start, an always-ready
consumer -- and prints the same ``RECORD``, ``CYCLES``, ``SATURATED``, ``Q``,
``POLICY`` and ``END`` lines, so :func:`qaccel.backends.iverilog.learner.parse_output` reads
them and ``cycles`` is the same number (docs/spec.md section 9.6). It also
prints ``SECONDS s``, the wall time of the run from start to done.

One executable per design (:func:`qaccel.backends.verilator.build.build` caches it): with
``load=False`` the design is the run's own ``qlearner_top.v`` (the map and
``q_init`` inline, like the ``iverilog`` backend); with ``load=True`` it is the
learner of the map's geometry with empty memories, loaded through the host
ports, so one executable serves every map, starting table and run of the same
size, action set, W and counter widths.
"""

import functools
import tempfile
from pathlib import Path
from string import Template

from amaranth.back import verilog as amaranth_verilog

from gateware.learn.learner import QLearner

from qaccel.backends.amaranth.learner import section11_options
from qaccel.backends.iverilog.learner import TOP, parse_output, plusargs, write_learner_verilog
from qaccel.memmap import MemMap
from qaccel.backends.verilator.inference import record_print
from qaccel.backends.verilator.build import (HARNESS_LIB, HARNESS_MAIN_END, HARNESS_MAIN_OPENING, HARNESS_RECORD_OR_TIMEOUT, HARNESS_START_LOOP, build, cpp_name, mask, model_includes)
from qaccel.backends.verilator.build import run as run_binary

#: The harness's ``+load`` (a ``string.Template`` fragment: ``${depth}`` and the write ports' members
#: ``${env_en}`` ... ``${q_data}``): ``env.hex`` and ``q.hex`` written through the host write ports,
#: one address a cycle, as the Icarus testbench's ``LOAD_IMAGES``.
LOAD_IMAGES = r"""  if (qh::flag("load")) {
    std::vector<std::string> env = qh::readmemh("env.hex", ${depth}), q = qh::readmemh("q.hex", ${depth});
    for (int i = 0; i < ${depth}; ++i) {
      tick();
      top->${env_en} = 1;
      top->${env_addr} = i;
      qh::set_hex(top->${env_data}, env[i]);
      top->${q_en} = 1;
      top->${q_addr} = i;
      qh::set_hex(top->${q_data}, q[i]);
    }
    tick();
    top->${env_en} = 0;
    top->${q_en} = 0;
  }
"""

#: The harness after the configuration's default members: the plusargs (``${config}``), reset, the
#: ``+load`` and the start, up to the cycle loop's ``done`` branch (both learners' harnesses).
#: A learner harness's configuration (``${config}``), time-out and three cycles of reset.
HARNESS_RESET = r"""${config}
  const uint64_t timeout = qh::arg("timeout", 1000000);
  top->eval();
  for (int i = 0; i < 3; ++i) tick();
  top->rst = 0;
"""
RESET_LOAD_START = HARNESS_RESET + LOAD_IMAGES + HARNESS_START_LOOP

#: The ``CYCLES``, ``SECONDS`` and ``SATURATED`` lines printed at ``done``.
CYCLES_LINE = r"""
      std::printf("CYCLES %llu\nSECONDS %.6f\nSATURATED %d\n", static_cast<unsigned long long>(cycle), s,
                  static_cast<int>(top->saturated));
"""

_MAIN = Template(HARNESS_MAIN_OPENING + r"""  top->mode = 0;
  top->start = 0;
  top->${ready} = 1;
  top->${q_rd_en} = 1;
  top->${pol_rd_en} = 1;
""" + RESET_LOAD_START + r"""${ecc_print}""" + CYCLES_LINE + r"""      for (int i = 0; i < ${depth}; ++i) {
        top->${q_rd_addr} = i;
        top->${pol_rd_addr} = i;
        top->eval();
        std::printf("Q %d %s\nPOLICY %d %s\n", i, qh::hex(top->${q_rd_data}).c_str(), i,
                    qh::hex(top->${pol_rd_data}).c_str());
      }
      std::printf("END\n");
      break;
    }
""" + HARNESS_RECORD_OR_TIMEOUT + r"""    tick();
  }
""" + HARNESS_MAIN_END)

_PORTS = {"ready": "results__ready", "valid": "results__valid", "env_en": "env_wr__en", "env_addr": "env_wr__addr",
          "env_data": "env_wr__data", "q_en": "q_wr__en", "q_addr": "q_wr__addr", "q_data": "q_wr__data",
          "q_rd_en": "q_rd__en", "q_rd_addr": "q_rd__addr", "q_rd_data": "q_rd__data",
          "pol_rd_en": "policy_rd__en", "pol_rd_addr": "policy_rd__addr", "pol_rd_data": "policy_rd__data"}


def harness(grid, cfg):
    """C++ text of the harness for the learner of ``grid``'s geometry with ``cfg``'s widths."""
    mm = MemMap(grid.rows, grid.cols)
    record_fmt, fields, ecc_print = record_print(cfg)
    # (plusarg, default, width) in the order of the Icarus testbench; the rewards are signed W-bit.
    inputs = [("episodes", 1, cfg.episode_bits), ("max_steps", 1, cfg.step_bits), ("start_a", 0, mm.row_bits),
              ("start_b", 0, mm.col_bits), ("sarsa", 0, 1), ("alpha", 0, 16), ("gamma", 0, 16), ("eps0", 0, 16),
              ("eps_min", 0, 16), ("decay", 0, 16), ("seed", 1, 32), ("slippery", 0, 1),
              ("r_step", 0, cfg.q_bits), ("r_obstacle", 0, cfg.q_bits), ("r_goal", 0, cfg.q_bits)]
    opts = section11_options(grid, cfg)      # the section 11 inputs the learner of this run has
    inputs += [("r_wall", 0, cfg.q_bits)] if opts["wall_reward"] else []
    inputs += [("random_starts", 0, 1)] if opts["random_starts"] else []
    config = "\n".join(f'  top->{name} = qh::arg("{name}", {dflt}) & {mask(bits)};' for name, dflt, bits in inputs)
    body = _MAIN.substitute(top=TOP, includes=model_includes(TOP), depth=mm.depth, config=config,
                            fields=fields, record_fmt=record_fmt, ecc_print=ecc_print,
                            **{k: cpp_name(p) for k, p in _PORTS.items()})
    return f"// Verilator harness for {TOP}: generated by qaccel.backends.verilator.learner.\n{HARNESS_LIB}{body}"


@functools.lru_cache(maxsize=16)
def blank_design(rows, cols, n_actions, q_bits, episode_bits, step_bits, ecc="none", walls=False, wall_reward=False,
                 random_starts=False, random_ties=False):
    """Verilog of the learner of this geometry, these widths, code and section 11 parameters
    (:func:`qaccel.backends.amaranth.learner.section11_options`) with empty memories."""
    return amaranth_verilog.convert(QLearner(rows, cols, n_actions, q_bits, episode_bits=episode_bits,
                                             step_bits=step_bits, trace=False, ecc=ecc, walls=walls,
                                             wall_reward=wall_reward, random_starts=random_starts,
                                             random_ties=random_ties), name=TOP, emit_src=False)


def learn_verilator(grid, cfg, q_init=None, workdir=None, load=False, cache=None):
    """The learner's Verilog compiled by Verilator: ``(LearnResult, cycles)``.

    ``workdir`` keeps the run's files (default: a temporary folder); ``load``
    writes the map and the starting table through the host ports and compiles
    a design shared by every map of this geometry (module docstring); ``cache``
    is the root of the cached builds (:func:`qaccel.backends.verilator.build.cache_root`).
    """
    with tempfile.TemporaryDirectory(prefix="qaccel-learn-verilator-") as tmp:
        work = Path(workdir or tmp)
        paths = write_learner_verilog(grid, cfg, work, q_init, design=not load)
        verilog = (blank_design(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, cfg.episode_bits, cfg.step_bits,
                                cfg.ecc, **section11_options(grid, cfg)) if load else paths["top"].read_text())
        exe = build(verilog, harness(grid, cfg), TOP, cache)
        out = run_binary(exe.binary, plusargs(grid, cfg, load), work, "verilator")
        return parse_output(out, grid, cfg, "verilator learner")
