"""The conveyor case's speed beside the seed thesis (docs/spec.md sections 13, 13.7): its Table 3 run of
200 episodes on the fixed-point model (``sw.conveyor.learn_conveyor``), on the float reference
(``sw.conveyor_env.train_conveyor``, one ``ConveyorEnv.step`` and two numpy updates a move), both
in this one process, and on the accelerator (``gateware.learn.conveyor.ConveyorLearner``) on the
Verilator backend, checked equal to the model, its cycles and their time at the synthesised Fmax
(cycles / Fmax), over ``--seeds`` seeds.

The accelerator's tables are flip-flops, so it runs with a view (``--view``, default 2: each state
offset clamped to -2..2; the seed's full offsets are too big to synthesise, qaccel.flow.conveyor);
the model and the float reference are timed both with the seed's full offsets and with that view.
The Fmax is the synthesis of that design (``qaccel.flow.conveyor.synthesize_conveyor`` into
``build/bench_conveyor/synth``, a few minutes), or read from a ``metrics.json`` of ``qaccel conveyor
--view V --synth`` given with ``--synth-metrics``.

The seed's 448 s for 200 episodes is a *published figure* (its Table 3, a Pygame window at 60 frames a
second with a 2 s pause after every caught or missed part), not a baseline run here: the ratios against
it say how far a run without a window is from that experiment, not how fast Pygame is. Its appendix
code pauses ``time.sleep(2)`` in ``draw_rect`` after each of the 200 episodes that end caught or missed
(189 + 11 in Table 3), so about 400 of its 448 s are those pauses; the script prints that split too.

Usage::

    python bench/conveyor_speed.py [--episodes 200] [--seeds 5] [--view 2] [--synth-metrics FILE]

Prints the table and writes ``build/bench_conveyor/result.json``. A benchmark, not a test: it asserts
nothing (a difference between the accelerator and the model is exit 1 naming it).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from qaccel.backends.iverilog.conveyor import TOP, design_verilog
from qaccel.backends.verilator.build import build
from qaccel.backends.verilator.conveyor import harness, learn_conveyor_verilator
from qaccel.commands.conveyor import first_difference
from qaccel.flow.conveyor import DEFAULT_SYNTH_VIEW, check_synth_size, synthesize_conveyor, table_bits
from sw.conveyor import SEED_TABLE3, SEED_TABLE3_SECONDS, ConveyorConfig, learn_conveyor
from sw.conveyor_env import train_conveyor

#: The seed's pause after each caught or missed part (``draw_rect``: ``time.sleep(2)``).
SEED_PAUSE_S = 2.0
OUT = Path("build/bench_conveyor")


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def software_row(name, seeds, run):
    """Time ``run(seed)`` (a result with ``steps`` and ``success()``) for each seed: the row's dict."""
    ts, steps, succ = [], [], []
    for seed in seeds:
        res, dt = timed(lambda: run(seed))
        ts.append(dt), steps.append(res.steps), succ.append(float(res.success()[-1]))
    return {"name": name, "seconds": float(np.median(ts)), "moves": float(np.mean(steps)),
            "success": float(np.mean(succ))}


def accelerator_row(cfgs):
    """The accelerator on Verilator for each config, checked equal to the model: its row's dict (cycles
    per seed, Verilator's median wall time, the build apart; :func:`main` adds the time at Fmax, that of
    the mean cycles, so that its moves/s is the total moves over the total time)."""
    _, build_s = timed(lambda: build(design_verilog(cfgs[0]), harness(cfgs[0]), TOP, OUT / "verilator-cache"))
    cycles, wall, steps, succ = [], [], [], []
    for c in cfgs:
        (res, n), dt = timed(lambda: learn_conveyor_verilator(c, cache=OUT / "verilator-cache"))
        diff = first_difference(res, learn_conveyor(c))
        if diff:
            sys.exit(f"seed {c.seed}: the accelerator (verilator) differs from the model: {diff}")
        cycles.append(n), wall.append(dt), steps.append(res.steps), succ.append(float(res.success()[-1]))
    return {"name": "accelerator (verilator, equal to the model)", "cycles": cycles, "equal_to_model": True,
            "verilator_seconds": float(np.median(wall)), "verilator_build_seconds": build_s, "moves": float(np.mean(steps)),
            "success": float(np.mean(succ))}


def fmax_of(cfg, metrics_path):
    """``(Fmax MHz, where from)``: from ``metrics_path`` (checked to be ``cfg``'s design) or a synthesis."""
    if metrics_path:
        m = json.loads(Path(metrics_path).read_text())
        if m.get("qaccel__conveyor__view") != cfg.view or m.get("qaccel__conveyor__table__bits") != table_bits(cfg):
            sys.exit(f"--synth-metrics {metrics_path}: not the design of --view {cfg.view} on the seed's grid "
                     f"(view {m.get('qaccel__conveyor__view')}, {m.get('qaccel__conveyor__table__bits')} table bits)")
        return m["qaccel__conveyor__fmax__mhz"], str(metrics_path)
    rep = synthesize_conveyor(cfg, OUT / "synth")
    return rep.timing.fmax_mhz, str(OUT / "synth" / "metrics.json")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=200, help="episodes a run (default 200, the seed's Table 3 row 4)")
    p.add_argument("--seeds", type=int, default=5, help="runs of each, seeds 1..K (default 5)")
    p.add_argument("--view", type=int, default=DEFAULT_SYNTH_VIEW,
                   help=f"the accelerator's view V (default {DEFAULT_SYNTH_VIEW})")
    p.add_argument("--synth-metrics", metavar="FILE", default=None,
                   help="metrics.json of `qaccel conveyor --view V --synth` (default: synthesise here)")
    args = p.parse_args()
    seeds = range(1, args.seeds + 1)
    cfgs = [ConveyorConfig.make(episodes=args.episodes, view=args.view, seed=s) for s in seeds]
    check_synth_size(cfgs[0])
    OUT.mkdir(parents=True, exist_ok=True)

    full = [software_row("fixed-point model (sw/conveyor.py)", seeds,
                         lambda s: learn_conveyor(ConveyorConfig.make(episodes=args.episodes, seed=s))),
            software_row("float reference (sw/conveyor_env.py)", seeds,
                         lambda s: train_conveyor(episodes=args.episodes, seed=s))]
    viewed = [software_row("fixed-point model (sw/conveyor.py)", seeds, lambda s: learn_conveyor(cfgs[s - 1])),
              software_row("float reference (sw/conveyor_env.py)", seeds,
                           lambda s: train_conveyor(cfgs[s - 1], episodes=args.episodes, seed=s))]
    acc = accelerator_row(cfgs)
    fmax, source = fmax_of(cfgs[0], args.synth_metrics)
    acc.update(fmax_mhz=fmax, fmax_from=source, seconds=float(np.mean(acc["cycles"])) / (fmax * 1e6))
    result = {"episodes": args.episodes, "seeds": list(seeds), "view": args.view,
              "seed_thesis_seconds": SEED_TABLE3_SECONDS.get(args.episodes), "full_offsets": full,
              "view_rows": viewed + [acc]}
    report(result)
    (OUT / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {OUT / 'result.json'}")


def report(result):
    """Print the rows of ``result`` (:func:`main`'s dict) with their ratios."""
    seed_s, n, acc = result["seed_thesis_seconds"], result["episodes"], result["view_rows"][-1]

    def line(r):
        vs = f"  seed's {seed_s} s / this = {seed_s / r['seconds']:,.0f}x" if seed_s else ""
        print(f"  {r['name']:<44} {r['seconds']:11.6f} s  {r['moves'] / r['seconds']:13,.0f} moves/s  "
              f"success {100 * r['success']:.1f} %{vs}")

    print(f"conveyor 10x10, {n} episodes, {len(result['seeds'])} seeds (median wall time of a run)")
    print("the seed's states (full offsets), in this process:")
    for r in result["full_offsets"]:
        line(r)
    print(f"--view {result['view']} (each offset clamped to -{result['view']}..{result['view']}):")
    for r in result["view_rows"]:
        line(r)
    print(f"    accelerator: {np.mean(acc['cycles']):,.0f} cycles a run (mean; {min(acc['cycles']):,}.."
          f"{max(acc['cycles']):,}) at its Fmax {acc['fmax_mhz']:.1f} MHz ({acc['fmax_from']}); "
          f"Verilator took {acc['verilator_seconds']:.2f} s a run (its build apart)")
    model, flt = result["view_rows"][0]["seconds"], result["view_rows"][1]["seconds"]
    print(f"  at --view {result['view']}: the float reference takes {flt / acc['seconds']:,.0f}x the accelerator's "
          f"time at Fmax, the fixed-point model {model / acc['seconds']:,.0f}x; float / model "
          f"{flt / model:.2f}x")
    if seed_s:
        row = next(r for r in SEED_TABLE3 if r[0] == n)
        paused = SEED_PAUSE_S * n
        print(f"seed thesis (published, not run here): {seed_s} s for {n} episodes, success {row[2]} %; "
              f"of it about {paused:.0f} s are its 2 s pauses after each of the {n} caught or missed "
              f"parts, leaving about {seed_s - paused:.0f} s of 60-frame/s Pygame steps")
        print(f"  against those {seed_s - paused:.0f} s: the accelerator at Fmax "
              f"{(seed_s - paused) / acc['seconds']:,.0f}x, the float reference (--view {result['view']}) "
              f"{(seed_s - paused) / flt:,.0f}x")
    else:
        print(f"(the seed's Table 3 times are for {sorted(SEED_TABLE3_SECONDS)} episodes only)")


if __name__ == "__main__":
    main()
