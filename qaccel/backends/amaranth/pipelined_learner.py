"""The ``amaranth`` backend of the pipelined learner: :class:`gateware.learn.pipelined.PipelinedLearner`
in ``amaranth.sim`` (docs/spec.md section 9.9).

:func:`learn_pipelined_amaranth` ``(grid, cfg, q_init=None, lag=0, ready=None, trace=None)`` builds the
learner for ``grid``, runs ``cfg`` exact (``lag`` 0) or lagged (``lag`` 3 or 5, section 9.8), drains the
records, reads the table back (a block-RAM read: the row a cycle after its address) and returns
``(LearnResult, cycles)``; the policy words are computed from the table read back (the learner has no
policy memory, section 9.3). With ``trace`` a list, one :class:`PipelinedCycle` per cycle with a step,
a stall or a write is appended.
"""

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from gateware.learn.pipelined import STAGES, PipelinedLearner, check_lag, stages_for
from sw.learn import LearnResult

from qaccel.backends.amaranth.inference import ready_function, run_simulation
from qaccel.backends.amaranth.learner import drain_records, episode_draws, rows_in_address_order, start_cell
from qaccel.learnconfig import policy_words
from qaccel.memmap import MemMap
from qaccel.pack import env_words

class PipelinedCycle(NamedTuple):
    """One cycle of the pipelined learner: the step taken (``step`` > 0: its number in the episode,
    ``a``, ``b`` the cell landed on, the actions), ``stall``, and the write ``(addr, entry, value)`` or None."""

    episode: int
    step: int
    a: int
    b: int
    chosen: int
    executed: int
    stall: bool
    write: tuple


def pipelined_walls(grid, cfg):
    """Whether the run ``cfg`` on ``grid`` needs the learner's walls form (docs/spec.md 11.1): a map
    with walls, or a blocked move's reward R_W other than R_T (the form with the input ``r_wall``)."""
    return grid.has_walls or cfg.r_wall != cfg.r_step


def build_pipelined(grid, cfg, q_init=None, trace=False, single_port=False):
    """The pipelined learner sized for ``grid`` and ``cfg`` (its depth :func:`stages_for` ``cfg.lag``,
    walls when :func:`pipelined_walls`, random ties with ``cfg.ties`` "random", docs/spec.md 11.3, exploring
    starts with ``cfg.starts`` "random", 11.2; SARSA with ``cfg.algo`` "sarsa", 9.9; the single-port form
    with ``single_port``, 9.9), its memories from the map and ``q_init``."""
    return PipelinedLearner(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                            step_bits=cfg.step_bits, env_init=env_words(grid),
                            q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)),
                            trace=trace, stages=stages_for(cfg.lag), walls=pipelined_walls(grid, cfg),
                            random_ties=cfg.ties == "random", single_port=single_port,
                            random_starts=cfg.starts == "random", sarsa=cfg.algo == "sarsa")


def pipelined_inputs(grid, cfg, lag):
    """The configuration inputs of a run (name -> unsigned value), the rewards in two's complement;
    ``r_wall`` only for the walls form (:func:`pipelined_walls`), then ``random_starts`` = 1 only with
    exploring starts (``start_a``, ``start_b`` are then the fallback cell, the first free one: 11.2)."""
    mask = (1 << cfg.q_bits) - 1
    a, b = start_cell(grid, cfg)
    inputs = {"episodes": cfg.episodes, "max_steps": cfg.max_steps, "start_a": a, "start_b": b,
              "alpha": cfg.alpha_q, "gamma": cfg.gamma_q, "eps0": cfg.eps0, "eps_min": cfg.eps_min,
              "decay": cfg.decay_q, "r_step": cfg.r_step & mask, "r_obstacle": cfg.r_obstacle & mask,
              "r_goal": cfg.r_goal & mask, "seed": cfg.seed, "slippery": int(cfg.slippery),
              "lagged": int(lag != 0)}
    if pipelined_walls(grid, cfg):
        inputs["r_wall"] = cfg.r_wall & mask
    if cfg.starts == "random":
        inputs["random_starts"] = 1
    return inputs


def run_limit(grid, cfg, single_port=False):
    """More cycles than any run can take: every step can stall S cycles, one more with walls (the
    wall cycle, docs/spec.md 9.9), one more in the single-port form (a port cycle); with exploring
    starts an episode's draws (16 at most, 11.2) and S + 1 cycles before its first draw."""
    extra = int(pipelined_walls(grid, cfg)) + int(single_port)
    draws = episode_draws(cfg) and episode_draws(cfg) + max(STAGES) + 1 + int(single_port)
    return (max(STAGES) + 1 + extra) * cfg.episodes * cfg.max_steps + draws * cfg.episodes + 16


async def run_pipelined(ctx, dut, grid, cfg, lag=0, ready=None, trace=None):
    """Configure, pulse ``start``, drain the records until ``done``: ``(records, cycles)``."""
    ready_fn = ready_function(ready)
    for name, value in pipelined_inputs(grid, cfg, lag).items():
        ctx.set(getattr(dut, name), value)
    ctx.set(dut.results.ready, 1 if ready_fn is None else int(bool(ready_fn(0))))
    ctx.set(dut.start, 1)
    await ctx.tick()
    ctx.set(dut.start, 0)
    watched = []
    if trace is not None:
        t = dut.trace
        watched = [t.valid, t.episode, t.step, t.a, t.b, t.chosen, t.executed, t.stall,
                   t.w_valid, t.w_addr, t.w_entry, t.w_value]

    def on_cycle(tv):
        tvalid, ep, st, ta, tb, ch, ex, stall, wv, wa, we, wval = tv
        if tvalid or stall or wv:
            trace.append(PipelinedCycle(ep, st if tvalid else 0, ta, tb, ch, ex, bool(stall),
                                        (wa, we, wval) if wv else None))

    limit = run_limit(grid, cfg, dut.single_port)
    return await drain_records(ctx, dut, cfg.episodes, ready_fn, limit, "amaranth pipelined learner",
                               watched, on_cycle)


async def read_back_sync(ctx, dut, grid):
    """The Q-table (software state order, int64), one row a cycle through the synchronous ``q_rd``."""
    mm = MemMap(grid.rows, grid.cols)
    q = np.zeros((grid.n_states, dut.n_actions), dtype=np.int64)
    for a in range(grid.rows):
        for b in range(grid.cols):
            ctx.set(dut.q_rd.addr, mm.address(a, b))
            await ctx.tick()
            q[grid.state(a, b)] = [int(v) for v in ctx.get(dut.q_rd.data)]
    return q


def learn_pipelined_amaranth(grid, cfg, q_init=None, lag=0, ready=None, trace=None, vcd=None, single_port=False):
    """One learning run on a freshly elaborated pipelined learner (its single-port form with
    ``single_port``): ``(LearnResult, cycles)``."""
    check_lag(lag)
    dut = build_pipelined(grid, replace(cfg, lag=lag), q_init, trace=trace is not None, single_port=single_port)
    out = {}

    async def testbench(ctx):
        records, cycles = await run_pipelined(ctx, dut, grid, cfg, lag, ready, trace)
        q = await read_back_sync(ctx, dut, grid)
        steps = sum(r.steps for r in records)
        out["result"] = LearnResult(records, q, policy_words(q, cfg.q_bits), bool(ctx.get(dut.saturated)),
                                    steps, steps)
        out["cycles"] = cycles

    run_simulation(dut, testbench, vcd)
    return out["result"], out["cycles"]
