"""The eight-learner top (docs/spec.md section 9.7) in ``amaranth.sim``: :func:`learn_interleaved_amaranth`.

``(grid, cfg, q_init=None, ready=None) -> (list of LearnResult, cycles)``: builds
:class:`gateware.interleaved_learner.InterleavedLearner` for ``grid`` (environment from the
map, every Q bank from ``q_init`` or zero), runs ``cfg`` (a
:class:`qaccel.learnconfig.LearnConfig`), drains the records, reads every bank back through
the host read port (one cycle per row) and splits the records by learner. ``cycles`` counts
from the cycle in which ``start`` is 1 to the first with ``done`` = 1.
"""

import numpy as np
from amaranth.sim import Simulator

from gateware.interleaved_learner import AGENT_BITS, AGENTS, InterleavedLearner
from sw.learn import LearnResult

from .learn_amaranth import rows_in_address_order
from .learnconfig import policy_words
from .memmap import MemMap
from .pack import env_words
from .record import decode
from .sim_amaranth import CLOCK_PERIOD, drive_ready, ready_function


def build(grid, cfg, q_init=None):
    """The eight-learner top sized for ``grid`` and ``cfg``, memories from the map and ``q_init``."""
    return InterleavedLearner(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                              step_bits=cfg.step_bits, env_init=env_words(grid),
                              q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)))


def config_values(grid, cfg, q_bits):
    """Every configuration input of the learner for ``cfg`` (rewards in two's complement)."""
    mask = (1 << q_bits) - 1
    return {"sarsa": int(cfg.algo == "sarsa"), "episodes": cfg.episodes, "max_steps": cfg.max_steps, "start_a": grid.start[0],
            "start_b": grid.start[1], "seed": cfg.seed, "slippery": int(cfg.slippery),
            "alpha": cfg.alpha_q, "gamma": cfg.gamma_q, "eps0": cfg.eps0, "eps_min": cfg.eps_min,
            "decay": cfg.decay_q, "r_step": cfg.r_step & mask, "r_obstacle": cfg.r_obstacle & mask,
            "r_goal": cfg.r_goal & mask}


async def start_run(ctx, dut, grid, cfg, ready=1):
    """Drive every configuration input for ``cfg`` and the consumer's ``ready``, pulse ``start``
    (cycle 0) and return after that edge: the start of a testbench of the eight-learner top."""
    for name, value in config_values(grid, cfg, dut.q_bits).items():
        ctx.set(getattr(dut, name), value)
    ctx.set(dut.results.ready, ready)
    ctx.set(dut.start, 1)
    await ctx.tick()
    ctx.set(dut.start, 0)


def split_results(grid, records, tables, saturated, n_actions, q_bits):
    """One :class:`LearnResult` per learner from the run's records (each with its ``agent``),
    the banks read back (``tables[k]`` in software state order) and the saturation bits."""
    out = []
    for k in range(AGENTS):
        recs = [r for r in records if r.agent == k]
        steps = sum(r.steps for r in recs)
        out.append(LearnResult(recs, tables[k], policy_words(tables[k], q_bits), bool(saturated >> k & 1),
                               steps, steps))
    return out


def learn_interleaved_amaranth(grid, cfg, q_init=None, ready=None):
    """One eight-learner run in ``amaranth.sim``: ``(list of LearnResult, cycles)`` (module docstring)."""
    dut = build(grid, cfg, q_init)
    mm = MemMap(grid.rows, grid.cols)
    ready_fn = ready_function(ready)
    out = {}

    async def testbench(ctx):
        await start_run(ctx, dut, grid, cfg, 1 if ready_fn is None else int(bool(ready_fn(0))))
        records, edge, stalls = [], 0, 0
        limit = AGENTS * (cfg.episodes * (cfg.max_steps + 1) + 1) + 4 * AGENTS + 16  # a bubble per episode at most
        tick = ctx.tick().sample(dut.done, dut.results.valid, dut.results.ready, dut.results.payload.as_value())
        while True:
            edge += 1
            stalls += drive_ready(ctx, dut.results.ready, ready_fn, edge)
            _, _, done, valid, rdy, payload = await tick
            if done:
                break
            if valid and rdy:
                records.append(decode(payload, dut.episode_bits, dut.step_bits, AGENT_BITS))
            if edge > limit + stalls:
                raise RuntimeError(f"amaranth eight-learner simulation: no done after {edge} cycles "
                                   f"({len(records)} of {AGENTS * cfg.episodes} records)")
        out["cycles"], out["records"] = edge, records
        out["saturated"] = ctx.get(dut.saturated)
        tables = np.zeros((AGENTS, grid.n_states, cfg.n_actions), dtype=np.int64)
        cells = [(a, b) for a in range(grid.rows) for b in range(grid.cols)]
        for k in range(AGENTS):
            for a, b in cells:
                ctx.set(dut.q_rd.addr, (k << mm.addr_bits) | mm.address(a, b))
                await ctx.tick()
                tables[k, grid.state(a, b)] = [int(v) for v in ctx.get(dut.q_rd.data)]
        out["tables"] = tables

    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    sim.add_testbench(testbench)
    sim.run()
    if len(out["records"]) != AGENTS * cfg.episodes:
        raise RuntimeError(f"amaranth eight-learner simulation: {len(out['records'])} records for "
                           f"{AGENTS * cfg.episodes} episodes")
    return split_results(grid, out["records"], out["tables"], out["saturated"], cfg.n_actions, cfg.q_bits), \
        out["cycles"]
