"""Double Q-learning on the ``amaranth`` backend: :class:`gateware.learn.double.DoubleQLearner` in
``amaranth.sim`` (docs/spec.md 9.10).

:func:`learn_double_amaranth` ``(grid, cfg, q_init=None, ready=None, vcd=None)`` builds the learner
for ``grid`` (:func:`build`), drives its run-time inputs (:func:`input_values`), pulses ``start``, takes
the records until ``done`` and reads both tables back through the host ports. It returns
``(DoubleResult, cycles)``, ``cycles`` from the cycle with ``start`` (cycle 0) to the first with
``done``, read-back excluded, as :mod:`qaccel.backends.amaranth.learner` counts.
"""

import numpy as np

from gateware.learn.double import STEP_CYCLES, DoubleQLearner
from qaccel.backends.amaranth.inference import ready_function, run_simulation
from qaccel.backends.amaranth.learner import drain_records, rows_in_address_order
from qaccel.memmap import MemMap
from qaccel.pack import env_words
from sw.double import DoubleResult, double_policy_words, mean_table


def build(grid, cfg, q_init=None):
    """The double learner sized for ``grid`` and ``cfg``, both tables from ``q_init`` (or zero)."""
    return DoubleQLearner(grid.rows, grid.cols, cfg.q_bits, cfg.episode_bits, cfg.step_bits, env_words(grid),
                          q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)),
                          walls=grid.has_walls)


def input_values(grid, cfg):
    """The run-time inputs of a :class:`DoubleQLearner` for ``cfg`` on ``grid``, by port name (rewards signed)."""
    a, b = grid.start
    return {"seed": cfg.seed, "episodes": cfg.episodes, "max_steps": cfg.max_steps, "slippery": int(cfg.slippery),
            "start_a": a, "start_b": b, "alpha": cfg.alpha_q, "gamma": cfg.gamma_q, "eps0": cfg.eps0,
            "eps_min": cfg.eps_min, "decay": cfg.decay_q, "r_step": cfg.r_step, "r_obstacle": cfg.r_obstacle,
            "r_goal": cfg.r_goal, "r_wall": cfg.r_wall}


def cycle_limit(cfg):
    """An upper bound on a run's cycles (every episode at its step limit)."""
    return cfg.episodes * STEP_CYCLES * cfg.max_steps + 16


def result_of(grid, cfg, records, q_a, q_b, saturated):
    """The :class:`sw.double.DoubleResult` of a hardware run from its records and read-back tables."""
    steps = sum(r.steps for r in records)
    return DoubleResult(records, mean_table(q_a, q_b), double_policy_words(q_a, q_b, cfg.q_bits), bool(saturated),
                        steps, steps, q_a=q_a, q_b=q_b)


def read_tables(ctx, dut, grid):
    """Both tables (int64, software state order) through the host read ports."""
    mm = MemMap(grid.rows, grid.cols)
    out = []
    for addr, port in ((dut.qa_addr, dut.qa_data), (dut.qb_addr, dut.qb_data)):
        q = np.zeros((grid.n_states, dut.n_actions), dtype=np.int64)
        for a in range(grid.rows):
            for b in range(grid.cols):
                ctx.set(addr, mm.address(a, b))
                q[grid.state(a, b)] = [int(v) for v in ctx.get(port)]
        out.append(q)
    return out


def learn_double_amaranth(grid, cfg, q_init=None, ready=None, vcd=None, **options):
    """One double Q-learning run on a fresh :class:`DoubleQLearner`: ``(DoubleResult, cycles)`` (module
    docstring). ``ready`` the consumer's readiness as in :mod:`qaccel.backends.amaranth.inference`; ``vcd``
    a path; other ``options`` (``learner``) are ignored."""
    dut = build(grid, cfg, q_init)
    out = {}

    async def testbench(ctx):
        ready_fn = ready_function(ready)
        for name, value in input_values(grid, cfg).items():
            ctx.set(getattr(dut, name), value)
        ctx.set(dut.results.ready, 1 if ready_fn is None else int(bool(ready_fn(0))))
        ctx.set(dut.start, 1)
        await ctx.tick()                               # edge 0 samples start
        ctx.set(dut.start, 0)
        out["records"], out["cycles"] = await drain_records(ctx, dut, cfg.episodes, ready_fn, cycle_limit(cfg),
                                                            "amaranth double learner simulation")
        out["q_a"], out["q_b"] = read_tables(ctx, dut, grid)
        out["saturated"] = ctx.get(dut.saturated)

    run_simulation(dut, testbench, vcd)
    return result_of(grid, cfg, out["records"], out["q_a"], out["q_b"], out["saturated"]), out["cycles"]
