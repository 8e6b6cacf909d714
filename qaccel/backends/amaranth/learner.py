"""The ``amaranth`` learning backend: :class:`gateware.learn.learner.QLearner` in ``amaranth.sim``.

:func:`learn_amaranth` ``(grid, cfg, q_init=None, ready=None, trace=None, vcd=None)``
builds the learner for ``grid`` (environment SRAM initialised from the map,
Q memory from ``q_init`` or zero), runs the learning run ``cfg`` (a
:class:`qaccel.learnconfig.LearnConfig`), drains the record stream, then
reads the Q-table and the policy memory back through the host read ports.
It returns ``(LearnResult, cycles)``: ``cycles`` counts from the cycle in
which ``start`` is 1 (cycle 0) to the first with ``done`` = 1, read-back
excluded (docs/spec.md section 9.6). With ``trace`` a list, one
:class:`LearnCycle` per cycle with a step, a bubble or an update is appended
(the lanes' writes, for comparison with the model's :class:`sw.learn.LearnStep`).
``ready`` is the consumer's readiness as in :mod:`qaccel.backends.amaranth.inference`.

:func:`run_learner` and :func:`read_back` are the async testbench steps it is
made of, for testbenches of one's own.
"""

import numpy as np
from typing import NamedTuple


from gateware.learn.learner import QLearner
from sw.learn import LearnResult

from qaccel.memmap import MemMap
from qaccel.pack import env_words
from qaccel.prng import START_DRAWS
from qaccel.record import decode
from qaccel.backends.amaranth.inference import drive_ready, ready_function, run_simulation
from qaccel.tiles import Tile


class LearnCycle(NamedTuple):
    """What the learner did in one cycle: a step (``step`` > 0), a ``bubble``, and the lanes'
    writes ``updates`` as ``(address, action, value)`` tuples, the late lane's first."""

    episode: int
    step: int
    a: int
    b: int
    chosen: int
    executed: int
    tile: Tile
    bubble: bool
    updates: tuple


def rows_in_address_order(grid, q):
    """The integer table ``q`` (software state order) as Q memory rows in address order."""
    mm = MemMap(grid.rows, grid.cols)
    n = q.shape[1]
    rows = [[0] * n for _ in range(mm.depth)]
    for a in range(grid.rows):
        for b in range(grid.cols):
            rows[mm.address(a, b)] = [int(v) for v in q[grid.state(a, b)]]
    return rows


#: The docs/spec.md section 11 features every learner backend runs (the ``learn`` entry of ``Backend.features``).
LEARN_FEATURES = frozenset({"walls", "random_starts", "random_ties", "wall_reward"})


def section11_options(grid, cfg):
    """The :class:`QLearner` parameters of docs/spec.md section 11 a run on ``grid`` under ``cfg`` (a
    LearnConfig) needs: ``walls``, ``wall_reward`` (R_W other than R_T), ``random_starts``,
    ``random_ties``; all False for a run of sections 4-10, so its design is unchanged."""
    return {"walls": grid.has_walls, "wall_reward": cfg.r_wall != cfg.r_step,
            "random_starts": cfg.starts == "random", "random_ties": cfg.ties == "random"}


def start_cell(grid, cfg):
    """What ``start_a``/``start_b`` carry: the map's start, or with exploring starts the fallback
    cell, the first free cell in state order (docs/spec.md section 11.2)."""
    return grid.first_free() if getattr(cfg, "starts", "fixed") == "random" else grid.start


def episode_draws(cfg):
    """The most cycles an episode's exploring-start draws take: 16 with ``--starts random``, else 0."""
    return START_DRAWS if getattr(cfg, "starts", "fixed") == "random" else 0


def build(grid, cfg, q_init=None, trace=False, constant_hyper=False):
    """The learner sized for ``grid`` and ``cfg``, its memories initialised from the map and ``q_init``;
    with ``constant_hyper`` alpha_q and gamma_q are elaboration-time constants (``QLearner(hyper=...)``);
    the section 11 parameters from :func:`section11_options`."""
    return QLearner(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                    step_bits=cfg.step_bits, env_init=env_words(grid),
                    q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)),
                    trace=trace, hyper=(cfg.alpha_q, cfg.gamma_q) if constant_hyper else None,
                    ecc=cfg.ecc, **section11_options(grid, cfg))


def configure(ctx, dut, grid, cfg, mode=0):
    """Drive every configuration input of ``dut`` for ``cfg`` from ``grid``'s start: a learning run
    (``mode`` 0, ``cfg`` a LearnConfig) or a run of the learned policy (``mode`` 1, ``cfg`` a
    :class:`qaccel.runconfig.RunConfig`, its ``epsilon`` the fixed threshold)."""
    if mode:
        values = {"mode": 1, "episodes": cfg.episodes, "max_steps": cfg.max_steps, "eps0": cfg.epsilon,
                  "seed": cfg.seed, "slippery": int(cfg.slippery)}
    else:
        values = {"mode": 0, "sarsa": int(cfg.algo == "sarsa"), "episodes": cfg.episodes,
                  "max_steps": cfg.max_steps, "alpha": cfg.alpha_q, "gamma": cfg.gamma_q,
                  "eps0": cfg.eps0, "eps_min": cfg.eps_min, "decay": cfg.decay_q, "r_step": cfg.r_step,
                  "r_obstacle": cfg.r_obstacle, "r_goal": cfg.r_goal, "seed": cfg.seed,
                  "slippery": int(cfg.slippery)}
    a, b = start_cell(grid, cfg)
    values.update(start_a=a, start_b=b)
    if dut.exploring_starts:
        values["random_starts"] = int(cfg.starts == "random")
    if dut.wall_reward and not mode:
        values["r_wall"] = cfg.r_wall
    mask = (1 << dut.q_bits) - 1
    for name in ("r_step", "r_obstacle", "r_goal", "r_wall"):     # two's complement on unsigned ports
        if name in values:
            values[name] &= mask
    for name, value in values.items():
        ctx.set(getattr(dut, name), value)


async def drain_records(ctx, dut, episodes, ready_fn, limit, where, watched=(), on_cycle=None):
    """After ``start``: take the records of a learner until ``done`` (``ready_fn`` the consumer, see
    :mod:`qaccel.backends.amaranth.inference`): ``(records, cycles)``. Each cycle the signals
    ``watched`` are sampled and, if any, passed as a list to ``on_cycle``. RuntimeError naming
    ``where`` when there is no ``done`` within ``limit`` cycles (plus the consumer's stalls) or the
    records are not ``episodes``."""
    ecc = getattr(dut, "ecc", "none") != "none"
    tick = ctx.tick().sample(dut.done, dut.results.valid, dut.results.ready, dut.results.payload.as_value(),
                             *watched)
    records, edge, stalls = [], 0, 0
    while True:
        edge += 1
        stalls += drive_ready(ctx, dut.results.ready, ready_fn, edge)
        _, _, done, valid, rdy, payload, *tv = await tick
        if done:
            break
        if valid and rdy:
            records.append(decode(payload, dut.episode_bits, dut.step_bits, ecc=ecc))
        if tv:
            on_cycle(tv)
        if edge > limit + stalls:
            raise RuntimeError(f"{where}: no done after {edge} cycles ({len(records)} of {episodes} records)")
    if len(records) != episodes:
        raise RuntimeError(f"{where}: {len(records)} records for {episodes} episodes")
    return records, edge


async def run_learner(ctx, dut, grid, cfg, ready=None, trace=None, mode=0):
    """Configure, pulse ``start``, drain the records until ``done``: ``(records, cycles, steps)``."""
    ready_fn = ready_function(ready)
    configure(ctx, dut, grid, cfg, mode)
    ctx.set(dut.results.ready, 1 if ready_fn is None else int(bool(ready_fn(0))))
    ctx.set(dut.start, 1)
    await ctx.tick()                                   # edge 0 samples start
    ctx.set(dut.start, 0)
    watched, steps = [], [0]
    if trace is not None:
        t = dut.trace
        watched = [t.valid, t.episode, t.step, t.a, t.b, t.chosen, t.executed, t.tile, t.bubble,
                   t.a_valid, t.a_addr, t.a_entry, t.a_value, t.b_valid, t.b_addr, t.b_entry, t.b_value]

    def on_cycle(tv):
        (tvalid, ep, st, ta, tb, ch, ex, tile, bub, av, aa, ae, aval, bv, ba, be, bval) = tv
        steps[0] += tvalid
        ups = tuple(u for u, on in (((aa, ae, aval), av), ((ba, be, bval), bv)) if on)
        if tvalid or bub or ups:
            trace.append(LearnCycle(ep, st if tvalid else 0, ta, tb, ch, ex, Tile(tile), bool(bub), ups))

    # every step, bubble and draw takes a cycle; bubbles are at most one per episode, draws 16
    limit = cfg.episodes * (cfg.max_steps + 1 + episode_draws(cfg)) + MemMap(grid.rows, grid.cols).depth + 8
    records, edge = await drain_records(ctx, dut, cfg.episodes, ready_fn, limit, "amaranth learner simulation",
                                        watched, on_cycle)
    return records, edge, steps[0]


async def read_back(ctx, dut, grid):
    """The Q-table (software state order, int64) and the policy words, read through the host ports."""
    mm = MemMap(grid.rows, grid.cols)
    q = np.zeros((grid.n_states, dut.n_actions), dtype=np.int64)
    policy = [0] * grid.n_states
    for a in range(grid.rows):
        for b in range(grid.cols):
            ctx.set(dut.q_rd.addr, mm.address(a, b))
            ctx.set(dut.policy_rd.addr, mm.address(a, b))
            s = grid.state(a, b)
            q[s] = [int(v) for v in ctx.get(dut.q_rd.data)]
            policy[s] = int(ctx.get(dut.policy_rd.data))
    return q, policy


def learn_amaranth(grid, cfg, q_init=None, ready=None, trace=None, vcd=None, then_run=None, constant_hyper=False):
    """One learning run on a freshly elaborated learner; ``(LearnResult, cycles)`` (see the module docstring).

    With ``then_run`` a :class:`qaccel.runconfig.RunConfig`, the same learner then runs the policy
    it learned (``mode`` 1, docs/spec.md sections 4 and 7) and the result is
    ``(LearnResult, cycles, run records)``. ``constant_hyper`` builds the learner with
    alpha_q and gamma_q as constants (:func:`build`).
    """
    dut = build(grid, cfg, q_init, trace=trace is not None, constant_hyper=constant_hyper)
    out = {}

    async def testbench(ctx):
        records, cycles, steps = await run_learner(ctx, dut, grid, cfg, ready, trace)
        q, policy = await read_back(ctx, dut, grid)
        out["result"] = LearnResult(records, q, policy, bool(ctx.get(dut.saturated)), None, None)
        if dut.ecc != "none":
            out["result"].ecc = {"mode": dut.ecc, "corrected": ctx.get(dut.ecc_corrected),
                                 "detected": ctx.get(dut.ecc_detected), "error": ctx.get(dut.ecc_error)}
        out["cycles"], out["steps"] = cycles, steps
        if then_run is not None:
            out["run"], _, _ = await run_learner(ctx, dut, grid, then_run, ready, mode=1)

    run_simulation(dut, testbench, vcd)
    res = out["result"]
    res.steps = sum(r.steps for r in res.records)
    res.updates = res.steps  # one update per step (docs/spec.md section 9.2 step 5)
    if then_run is not None:
        return res, out["cycles"], out["run"]
    return res, out["cycles"]
