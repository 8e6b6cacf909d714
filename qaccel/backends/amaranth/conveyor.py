"""The conveyor case on the ``amaranth`` backend: :class:`gateware.learn.conveyor.ConveyorLearner` in
``amaranth.sim`` (docs/spec.md 13.7).

:func:`learn_conveyor_amaranth` ``(cfg, ready=None, vcd=None)`` builds the accelerator for a
:class:`sw.conveyor.ConveyorConfig`, drives its run-time inputs (:func:`input_values`), pulses
``start``, takes the records until ``done`` and reads both tables back through the host ports. It
returns ``(ConveyorResult, cycles)``, ``cycles`` from the cycle with ``start`` (cycle 0) to the first
with ``done``, read-back excluded, as :mod:`qaccel.backends.amaranth.learner` counts.
"""

import numpy as np

from gateware.learn.conveyor import STEP_CYCLES, ConveyorLearner
from qaccel.backends.amaranth.inference import drive_ready, ready_function, run_simulation
from qaccel.prng import START_DRAWS
from sw.conveyor import OUTCOMES, ConveyorResult, EpisodeRecord


def input_values(cfg):
    """The run-time inputs of a :class:`ConveyorLearner` for ``cfg``, by port name (rewards signed)."""
    arm, part = cfg.arm, cfg.part
    wa, wb = cfg.worker_cells()[0]     # the fallback cell of the worker draw (docs/spec.md 13.2)
    return {
        "seed": cfg.seed, "episodes": cfg.episodes, "max_moves": cfg.max_moves,
        "worker_rows": cfg.worker_rows, "worker_cols": cfg.worker_cols, "worker_a": wa, "worker_b": wb,
        "alpha_arm": arm.alpha_q, "gamma_arm": arm.gamma_q, "alpha_part": part.alpha_q, "gamma_part": part.gamma_q,
        "eps0": arm.eps0, "eps_min": arm.eps_min, "decay": arm.decay_q,
        "arm_r_step": arm.r_step, "arm_r_obstacle": arm.r_obstacle, "arm_r_goal": arm.r_goal,
        "part_r_step": part.r_step, "part_r_obstacle": part.r_obstacle, "part_r_goal": part.r_goal,
        "part_r_wall": part.r_wall,
    }


def cycle_limit(cfg):
    """An upper bound on a run's cycles (every episode at its 16 draws and its move budget)."""
    return cfg.episodes * (START_DRAWS + STEP_CYCLES * cfg.max_moves) + 16


def record_of(payload):
    """An :class:`EpisodeRecord` of a ``results`` payload (a dict of field values)."""
    return EpisodeRecord(int(payload["episode"]), OUTCOMES[int(payload["outcome"])], int(payload["moves"]),
                         (int(payload["worker_a"]), int(payload["worker_b"])),
                         int(payload["arm_return"]), int(payload["part_return"]))


async def run_conveyor(ctx, dut, cfg, ready=None):
    """Drive the inputs, pulse ``start``, take the records until ``done``: ``(records, cycles)``.
    RuntimeError when there is no ``done`` within :func:`cycle_limit` (plus the consumer's stalls)."""
    ready_fn = ready_function(ready)
    for name, value in input_values(cfg).items():
        ctx.set(getattr(dut, name), value)
    ctx.set(dut.results.ready, 1 if ready_fn is None else int(bool(ready_fn(0))))
    ctx.set(dut.start, 1)
    await ctx.tick()                                   # edge 0 samples start
    ctx.set(dut.start, 0)
    fields = list(dut.layout.members)
    p = dut.results.payload
    tick = ctx.tick().sample(dut.done, dut.results.valid, dut.results.ready, *[p[f] for f in fields])
    records, edge, stalls, limit = [], 0, 0, cycle_limit(cfg)
    while True:
        edge += 1
        stalls += drive_ready(ctx, dut.results.ready, ready_fn, edge)
        _, _, done, valid, rdy, *values = await tick
        if done:
            break
        if valid and rdy:
            records.append(record_of(dict(zip(fields, values))))
        if edge > limit + stalls:
            raise RuntimeError(f"amaranth conveyor simulation: no done after {edge} cycles "
                               f"({len(records)} of {cfg.episodes} records)")
    return records, edge


def read_tables(ctx, dut):
    """Both tables (int64, (arm_states, 4) and (part_states, 4)) through the host read ports."""
    out = []
    for addr, data_port, n in ((dut.arm_addr, dut.arm_data, dut.n_arm), (dut.part_addr, dut.part_data, dut.n_part)):
        q = np.zeros((n, 4), dtype=np.int64)
        for s in range(n):
            ctx.set(addr, s)
            q[s] = [int(v) for v in ctx.get(data_port)]
        out.append(q)
    return out


def learn_conveyor_amaranth(cfg, ready=None, vcd=None):
    """One conveyor run on a fresh :class:`ConveyorLearner`: ``(ConveyorResult, cycles)`` (module docstring).
    ``ready`` the consumer's readiness as in :mod:`qaccel.backends.amaranth.inference`; ``vcd`` a path."""
    dut = ConveyorLearner(cfg)
    out = {}

    async def testbench(ctx):
        out["records"], out["cycles"] = await run_conveyor(ctx, dut, cfg, ready)
        out["q_arm"], out["q_part"] = read_tables(ctx, dut)
        out["saturated"] = bool(ctx.get(dut.saturated))

    run_simulation(dut, testbench, vcd)
    records = out["records"]
    if len(records) != cfg.episodes:
        raise RuntimeError(f"amaranth conveyor simulation: {len(records)} records for {cfg.episodes} episodes")
    res = ConveyorResult(records, out["q_arm"], out["q_part"], out["saturated"], sum(r.moves for r in records))
    return res, out["cycles"]
