"""Simulation speed: clock cycles per second of Amaranth's simulator, Icarus and Verilator, in one run.

Two designs, both on thesis4x4:

- the inference top (``QAccelerator``) with the thesis Fig 3.9 table, ``--episodes``
  slippery episodes (default 10,000; step limit 100, seed 2022);
- the learner (``QLearner``), the thesis run ``LearnConfig.make(N, 100, slippery=True)``.

Each simulator runs the generated design through its own backend's driver:
``amaranth.sim`` (:mod:`qaccel.backends.amaranth.inference`, :mod:`qaccel.backends.amaranth.learner`), Icarus
(the testbench of :mod:`qaccel.backends.verilog` / :mod:`qaccel.backends.iverilog.learner` under ``vvp``)
and Verilator (the harness of :mod:`qaccel.backends.verilator.inference` /
:mod:`qaccel.backends.verilator.learner`). Every result is checked against the model and the
cycle counts against each other. Times exclude the one-time compile (Icarus's
``iverilog``, Verilator's build, reported separately: a Verilator build is cached
per design, so a second run of this script reports it as cached). Verilator is
timed twice: the process (start-up, reset and output included, as Icarus's
``vvp`` is) and its harness's own loop from start to done (``SECONDS``), each the
best of ``--repeat`` runs (default 5: the runs take milliseconds and a shared
machine's load shows in them; Icarus and Amaranth run once).

Amaranth's simulator is slow (thousands of cycles per second), so it runs
``--amaranth-episodes`` episodes (default 1,000; give the full count to run
the same runs); its rate is per cycle, comparable across run lengths.

    python bench/sim_speed.py [--episodes N] [--amaranth-episodes M] [--cache DIR] [--repeat R]

A benchmark, not a test: it asserts only that every simulator agrees with the model.
"""

import argparse
import tempfile
import time
from pathlib import Path

from qaccel.backends.iverilog import learner as learn_verilog
from qaccel.backends.iverilog import inference as sim_verilog
from qaccel.backends.amaranth.learner import learn_amaranth
from qaccel.backends.verilator.learner import harness as learn_harness
from qaccel.learnconfig import LearnConfig
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import simulate_amaranth
from qaccel.backends.verilator.inference import harness as sim_harness
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tools import run_tool
from qaccel.backends.verilator.build import build
from qaccel.backends.verilog import write_verilog
from sw.learn import learn
from sw.model import run as model_run


def icarus(paths, work, args, tb):
    """Compile and run a testbench under Icarus: (output, run seconds, compile seconds)."""
    c = run_tool(["iverilog", "-g2012", "-o", "bench.vvp", "-s", tb, paths["tb"].name, paths["top"].name], work,
                 log_path=work / "iverilog.log")
    r = run_tool(["vvp", "-n", "bench.vvp"] + args, work, log_path=work / "vvp.log")
    return r.output, r.seconds, c.seconds


def verilator(verilog, harness, top, work, args, cache, repeat):
    """Build (or find) a Verilator executable and run it ``repeat`` times: (output, best process seconds,
    best loop seconds, compile note)."""
    exe = build(verilog, harness, top, cache)
    runs = [run_tool([str(exe.binary)] + args, work, log_path=work / "verilator.log") for _ in range(repeat)]
    loops = [next(float(line.split()[1]) for line in r.output.splitlines() if line.startswith("SECONDS "))
             for r in runs]
    return runs[0].output, min(r.seconds for r in runs), min(loops), (f"{exe.seconds:.1f}" if exe.compiled
                                                                       else "cached")


def timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t


def inference(n, n_amaranth, cache, work, repeat):
    grid, q = load_map("thesis4x4"), from_gymnasium(FIG_3_9_GYM)
    image = pack(grid, q)
    run = RunConfig.make(n, 100, seed=2022, slippery=True)
    want = model_run(grid, q, n, 100, 0, 2022, True)
    paths = write_verilog(image, run, work)
    args = sim_verilog.plusargs(grid.start, run)
    out, t_iv, c_iv = icarus(paths, work, args, "tb_qaccel")
    rec_iv, cyc = sim_verilog.parse_output(out, run, "iverilog")
    top = paths["top"].read_text()
    out, t_vl, loop_vl, c_vl = verilator(top, sim_harness(image, run), "qaccel_top", work, args, cache, repeat)
    rec_vl, cyc_vl = sim_verilog.parse_output(out, run, "verilator")
    assert rec_iv == want and rec_vl == want and cyc_vl == cyc, "a simulator disagrees with the model"

    run_a = RunConfig.make(n_amaranth, 100, seed=2022, slippery=True)
    (rec_a, cyc_a), t_a = timed(simulate_amaranth, image, grid.start, run_a)
    assert rec_a == want[:n_amaranth] and cyc_a == sum(r.steps for r in rec_a) + 2
    assert cyc == sum(r.steps for r in want) + 2
    return (f"inference top, thesis Fig 3.9 table, {n:,} slippery episodes of thesis4x4",
            [("amaranth.sim", n_amaranth, cyc_a, t_a, "-"), ("Icarus (vvp)", n, cyc, t_iv, f"{c_iv:.2f}"),
             ("Verilator (process)", n, cyc, t_vl, c_vl), ("Verilator (loop only)", n, cyc, loop_vl, "")])


def learner(n, n_amaranth, cache, work, repeat):
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(n, 100, slippery=True)
    want = learn(grid, cfg)
    paths = learn_verilog.write_learner_verilog(grid, cfg, work)
    args = learn_verilog.plusargs(grid, cfg)
    out, t_iv, c_iv = icarus(paths, work, args, learn_verilog.TB)
    res_iv, cyc = learn_verilog.parse_output(out, grid, cfg, "iverilog")
    top = paths["top"].read_text()
    out, t_vl, loop_vl, c_vl = verilator(top, learn_harness(grid, cfg), learn_verilog.TOP, work, args, cache,
                                         repeat)
    res_vl, cyc_vl = learn_verilog.parse_output(out, grid, cfg, "verilator")
    for res in (res_iv, res_vl):
        assert first_learn_difference(res, want) is None, "a simulator disagrees with the model"
    assert cyc_vl == cyc

    cfg_a = LearnConfig.make(n_amaranth, 100, slippery=True)
    (res_a, cyc_a), t_a = timed(learn_amaranth, grid, cfg_a)
    assert first_learn_difference(res_a, learn(grid, cfg_a)) is None
    return (f"learner, LearnConfig.make({n}, 100, slippery=True) on thesis4x4 ({want.steps:,} steps)",
            [("amaranth.sim", n_amaranth, cyc_a, t_a, "-"), ("Icarus (vvp)", n, cyc, t_iv, f"{c_iv:.2f}"),
             ("Verilator (process)", n, cyc, t_vl, c_vl), ("Verilator (loop only)", n, cyc, loop_vl, "")])


def show(title, rows):
    print(f"\n== {title} ==")
    print(f"{'simulator':24}{'episodes':>10}{'cycles':>12}{'seconds':>11}{'cycles/s':>15}{'vs Icarus':>11}"
          f"{'compile s':>11}")
    base = next(c / s for name, _, c, s, _ in rows if name.startswith("Icarus"))
    for name, eps, cycles, sec, compile_s in rows:
        print(f"{name:24}{eps:>10,}{cycles:>12,}{sec:>11.4f}{cycles / sec:>15,.0f}{cycles / sec / base:>10.2f}x"
              f"{compile_s:>11}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=10000)
    p.add_argument("--amaranth-episodes", type=int, default=1000,
                   help="episodes of the amaranth.sim runs (default 1,000)")
    p.add_argument("--cache", help="Verilator build cache (default: qaccel.backends.verilator.build.cache_root())")
    p.add_argument("--repeat", type=int, default=5, help="Verilator runs, the best one counted (default 5)")
    args = p.parse_args(argv)
    n_a = min(args.amaranth_episodes, args.episodes)
    with tempfile.TemporaryDirectory(prefix="qaccel-bench-") as tmp:
        for name, fn in (("inference", inference), ("learner", learner)):
            work = Path(tmp) / name
            work.mkdir()
            show(*fn(args.episodes, n_a, args.cache, work, max(1, args.repeat)))
    print(f"\nseconds: wall time of one run, compile excluded (amaranth.sim: elaboration included, a fraction "
          f"of a second; Verilator: the best of {max(1, args.repeat)} runs); every result equals the model; "
          f"cycles as docs/spec.md 8.2 and 9.6.")


if __name__ == "__main__":
    main()
