"""The eight-learner top (docs/spec.md section 9.7) in ``amaranth.sim``: :func:`learn_eight_amaranth`.

``(grid, cfg, q_init=None, ready=None, runs=8) -> (list of LearnResult, cycles)``: builds
:class:`gateware.learn.eight.EightLearners` for ``grid`` (environment from the
map, every Q bank from ``q_init`` or zero), runs ``cfg`` (a
:class:`qaccel.learnconfig.LearnConfig`) as a job of ``runs`` runs, takes the records and the
drained table rows (``tables``; with 8 runs, the banks read back through the host port, one
cycle per row) and splits both by run. ``cycles`` counts from the cycle in
which ``start`` is 1 to the first with ``done`` = 1.
"""

import numpy as np

from gateware.learn.eight import AGENTS, RUN_BITS, EightLearners
from sw.learn import LearnResult

from qaccel.backends.amaranth.learner import rows_in_address_order
from qaccel.learnconfig import MAX_RUNS, policy_words
from qaccel.memmap import MemMap
from qaccel.pack import env_words
from qaccel.prng import START_DRAWS
from qaccel.record import decode
from qaccel.backends.amaranth.inference import drive_ready, ready_function, run_simulation


#: What the eight-learner top does of docs/spec.md section 11 (:data:`qaccel.backends.base.FEATURES`), on
#: every backend that runs it.
EIGHT_FEATURES = frozenset({"walls", "wall_reward", "random_starts", "random_ties"})


def options(grid, cfg):
    """The docs/spec.md section 11 options of the top a run on ``grid`` under ``cfg`` needs (each False
    when not asked for, so the design is then the one without them)."""
    return {"walls": grid.has_walls, "wall_reward": cfg.r_wall != cfg.r_step,
            "random_starts": cfg.starts == "random", "random_ties": cfg.ties == "random"}


def build(grid, cfg, q_init=None):
    """The eight-learner top sized for ``grid`` and ``cfg``, memories from the map and ``q_init``."""
    return EightLearners(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                              step_bits=cfg.step_bits, env_init=env_words(grid),
                              q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)),
                              **options(grid, cfg))


def config_values(grid, cfg, q_bits, runs=AGENTS):
    """Every configuration input of the learner for ``cfg`` and a job of ``runs`` runs (rewards in
    two's complement); with exploring starts the start inputs are the fallback cell, the first free
    cell (docs/spec.md section 11.2), and the option inputs follow."""
    mask = (1 << q_bits) - 1
    opts = options(grid, cfg)
    start = grid.first_free() if opts["random_starts"] else grid.start
    values = {"sarsa": int(cfg.algo == "sarsa"), "episodes": cfg.episodes, "max_steps": cfg.max_steps,
              "start_a": start[0], "start_b": start[1], "seed": cfg.seed, "slippery": int(cfg.slippery),
              "alpha": cfg.alpha_q, "gamma": cfg.gamma_q, "eps0": cfg.eps0, "eps_min": cfg.eps_min,
              "decay": cfg.decay_q, "r_step": cfg.r_step & mask, "r_obstacle": cfg.r_obstacle & mask,
              "r_goal": cfg.r_goal & mask, "runs": runs}
    extra = {"wall_reward": ("r_wall", cfg.r_wall & mask), "random_starts": ("random_starts", 1),
             "random_ties": ("random_ties", 1)}
    values.update(extra[name] for name, on in opts.items() if on and name in extra)
    return values


async def start_run(ctx, dut, grid, cfg, ready=1, runs=AGENTS):
    """Drive every configuration input for ``cfg`` and ``runs``, the consumers' ``ready`` (records
    and table rows), pulse ``start`` (cycle 0) and return after that edge: the start of a
    testbench of the eight-learner top."""
    for name, value in config_values(grid, cfg, dut.q_bits, runs).items():
        ctx.set(getattr(dut, name), value)
    ctx.set(dut.results.ready, ready)
    ctx.set(dut.tables.ready, ready)
    ctx.set(dut.start, 1)
    await ctx.tick()
    ctx.set(dut.start, 0)


def bank_tables(grid, banks, saturated, n_actions):
    """``(tables, saturated)`` of a job of 8 runs from the banks read back (``banks[address]`` a row,
    address = learner * depth + cell) and the ``saturated`` output bits: run k is in bank k."""
    mm = MemMap(grid.rows, grid.cols)
    tables = np.zeros((AGENTS, grid.n_states, n_actions), dtype=np.int64)
    for k in range(AGENTS):
        for a in range(grid.rows):
            for b in range(grid.cols):
                tables[k, grid.state(a, b)] = banks[(k << mm.addr_bits) | mm.address(a, b)]
    return tables, [bool(saturated >> k & 1) for k in range(AGENTS)]


def table_rows(grid, rows, n_actions, runs):
    """``(tables, saturated)`` from drained rows ``(run, address, saturated, values)``: tables of shape
    (runs, n_states, n_actions) in software state order, one flag per run. RuntimeError unless every
    run delivered every cell exactly once."""
    mm = MemMap(grid.rows, grid.cols)
    state = {mm.address(a, b): grid.state(a, b) for a in range(grid.rows) for b in range(grid.cols)}
    tables = np.zeros((runs, grid.n_states, n_actions), dtype=np.int64)
    seen, saturated = set(), [False] * runs
    for run, addr, sat, values in rows:
        if run >= runs or addr not in state or (run, addr) in seen:
            raise RuntimeError(f"table row of run {run} at address {addr}: not expected")
        seen.add((run, addr))
        tables[run, state[addr]] = values
        saturated[run] = bool(sat)
    if len(seen) != runs * grid.n_states:
        raise RuntimeError(f"{len(seen)} table rows for {runs} runs of {grid.n_states} cells")
    return tables, saturated


def split_results(records, tables, saturated, q_bits):
    """One :class:`LearnResult` per run from the job's records (each with its run as ``agent``),
    the drained tables (``tables[j]`` in software state order) and the saturation flags."""
    out = []
    for j in range(len(tables)):
        recs = [r for r in records if r.agent == j]
        steps = sum(r.steps for r in recs)
        out.append(LearnResult(recs, tables[j], policy_words(tables[j], q_bits), saturated[j], steps, steps))
    return out


def check_runs(runs):
    """ValueError unless ``runs`` is a job's number of runs, AGENTS..MAX_RUNS (docs/spec.md 9.7)."""
    if not (isinstance(runs, int) and AGENTS <= runs <= MAX_RUNS):
        raise ValueError(f"runs {runs!r}: expected an integer {AGENTS}..{MAX_RUNS}")


def cycle_limit(grid, cfg, runs):
    """Cycles after which a job of ``runs`` runs is overdue: a bubble per episode at most (with
    exploring starts 16 draws too), every run on one learner's passes, its drain included."""
    per_episode = cfg.max_steps + 1 + (START_DRAWS if cfg.starts == "random" else 0)
    return AGENTS * runs * (cfg.episodes * per_episode + 1 + grid.n_states) + 4 * AGENTS + 16


def learn_eight_amaranth(grid, cfg, q_init=None, ready=None, runs=AGENTS, tables_ready=None):
    """One eight-learner job of ``runs`` runs in ``amaranth.sim``: ``(list of LearnResult, cycles)``
    (module docstring). ``ready`` is the records consumer's (None: always ready), ``tables_ready``
    the table rows' (None: as ``ready``), each a probability, a pattern or a function of the cycle."""
    check_runs(runs)
    dut = build(grid, cfg, q_init)
    ready_fn = ready_function(ready)
    tables_fn = ready_fn if tables_ready is None else ready_function(tables_ready)
    out = {}

    async def testbench(ctx):
        await start_run(ctx, dut, grid, cfg, 1 if ready_fn is None else int(bool(ready_fn(0))), runs)
        if tables_fn is not None:
            ctx.set(dut.tables.ready, int(bool(tables_fn(0))))
        records, rows, edge, stalls = [], [], 0, 0
        limit = cycle_limit(grid, cfg, runs)
        t = dut.tables
        tick = ctx.tick().sample(dut.done, dut.results.valid, dut.results.ready, dut.results.payload.as_value(),
                                 t.valid, t.ready, t.payload.run, t.payload.addr, t.payload.saturated, t.payload.row)
        while True:
            edge += 1
            stalls += drive_ready(ctx, dut.results.ready, ready_fn, edge)
            stalls += drive_ready(ctx, t.ready, tables_fn, edge)
            _, _, done, valid, rdy, payload, t_valid, t_rdy, run, addr, sat, row = await tick
            if done:
                break
            if valid and rdy:
                records.append(decode(payload, dut.episode_bits, dut.step_bits, RUN_BITS))
            if t_valid and t_rdy:
                rows.append((run, addr, sat, [int(v) for v in row]))
            if edge > limit + stalls:
                raise RuntimeError(f"amaranth eight-learner simulation: no done after {edge} cycles "
                                   f"({len(records)} of {runs * cfg.episodes} records)")
        out["cycles"], out["records"], out["rows"] = edge, records, rows
        if runs == AGENTS:
            out["saturated"], banks = ctx.get(dut.saturated), {}
            mm = MemMap(grid.rows, grid.cols)
            for addr in range(AGENTS * mm.depth):
                ctx.set(dut.q_rd.addr, addr)
                await ctx.tick()
                banks[addr] = [int(v) for v in ctx.get(dut.q_rd.data)]
            out["banks"] = banks

    run_simulation(dut, testbench)
    if len(out["records"]) != runs * cfg.episodes:
        raise RuntimeError(f"amaranth eight-learner simulation: {len(out['records'])} records for "
                           f"{runs * cfg.episodes} episodes")
    if runs == AGENTS:
        if out["rows"]:
            raise RuntimeError("amaranth eight-learner simulation: table rows drained in a job of 8 runs")
        tables, saturated = bank_tables(grid, out["banks"], out["saturated"], cfg.n_actions)
    else:
        tables, saturated = table_rows(grid, out["rows"], cfg.n_actions, runs)
    return split_results(out["records"], tables, saturated, cfg.q_bits), out["cycles"]
