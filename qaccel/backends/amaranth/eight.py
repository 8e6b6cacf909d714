"""The eight-learner top (docs/spec.md section 9.7) in ``amaranth.sim``: :func:`learn_eight_amaranth`.

``(grid, cfg, q_init=None, ready=None, runs=8) -> (list of LearnResult, cycles)``: builds
:class:`gateware.learn.eight.EightLearners` for ``grid`` (environment from the
map, every Q bank from ``q_init`` or zero), runs ``cfg`` (a
:class:`qaccel.learnconfig.LearnConfig`) as a job of ``runs`` runs, takes the records and the
drained table rows (``tables``; with 8 runs, the banks read back through the host port, one
cycle per row) and splits both by run. ``cycles`` counts from the cycle in
which ``start`` is 1 to the first with ``done`` = 1.
"""

from dataclasses import replace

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


def options(grid, cfg, settings=None):
    """The docs/spec.md section 11 options of the top a run on ``grid`` under ``cfg`` needs (each False
    when not asked for, so the design is then the one without them); with per-run ``settings`` exploring
    starts are on when any run asks for them."""
    starts = [c.starts for c in settings] if settings is not None else [cfg.starts]
    return {"walls": grid.has_walls, "wall_reward": cfg.r_wall != cfg.r_step,
            "random_starts": "random" in starts, "random_ties": cfg.ties == "random"}


#: The LearnConfig fields a run may have of its own with per-run settings (docs/spec.md 9.7).
PER_RUN = ("alpha_q", "gamma_q", "eps0", "eps_min", "decay_q", "seed", "episodes", "starts")


def job_config(settings):
    """The job's LearnConfig of per-run ``settings`` (a list of LearnConfig): the first run's with the
    most episodes of any run and, if any run has them, exploring starts (what bounds the job's
    cycles). ValueError unless every run agrees with it but in :data:`PER_RUN`."""
    cfg = replace(settings[0], episodes=max(c.episodes for c in settings),
                  starts="random" if any(c.starts == "random" for c in settings) else "fixed")
    for j, c in enumerate(settings):
        if replace(c, **{k: getattr(cfg, k) for k in PER_RUN}) != cfg:
            diff = [k for k in vars(cfg) if k not in PER_RUN and getattr(c, k) != getattr(cfg, k)]
            raise ValueError(f"run settings {j}: {', '.join(diff)} differ from run 0's; only {', '.join(PER_RUN)} "
                             f"may differ between the runs of a job")
    return cfg


def run_settings(grid, settings):
    """The run-settings words (dicts, :func:`gateware.learn.run_settings.settings_layout`) of ``settings``:
    with exploring starts the start cell is the fallback, the first free cell (docs/spec.md 11.2)."""
    any_random = any(c.starts == "random" for c in settings)
    words = []
    for c in settings:
        a, b = grid.first_free() if c.starts == "random" else grid.start
        word = {"alpha": c.alpha_q, "gamma": c.gamma_q, "eps0": c.eps0, "eps_min": c.eps_min, "decay": c.decay_q,
                "seed": c.seed, "episodes": c.episodes, "start_a": a, "start_b": b}
        if any_random:
            word["random_starts"] = int(c.starts == "random")
        words.append(word)
    return words


def build(grid, cfg, q_init=None, settings=None):
    """The eight-learner top sized for ``grid`` and ``cfg``, memories from the map and ``q_init``; with
    ``settings`` (a LearnConfig per run, :func:`job_config` giving ``cfg``) the per-run settings design."""
    opts = options(grid, cfg, settings)
    if settings is not None:
        opts["run_settings"] = run_settings(grid, settings)
    return EightLearners(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                              step_bits=cfg.step_bits, env_init=env_words(grid),
                              q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)),
                              **opts)


def config_values(grid, cfg, q_bits, runs=AGENTS, settings=None):
    """Every configuration input of the learner for ``cfg`` and a job of ``runs`` runs (rewards in
    two's complement); with exploring starts the start inputs are the fallback cell, the first free
    cell (docs/spec.md section 11.2), and the option inputs follow (``settings``: per-run settings,
    which the design then takes from its memory instead)."""
    mask = (1 << q_bits) - 1
    opts = options(grid, cfg, settings)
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


async def start_run(ctx, dut, grid, cfg, ready=1, runs=AGENTS, settings=None):
    """Drive every configuration input for ``cfg`` and ``runs``, the consumers' ``ready`` (records
    and table rows), pulse ``start`` (cycle 0) and return after that edge: the start of a
    testbench of the eight-learner top."""
    for name, value in config_values(grid, cfg, dut.q_bits, runs, settings).items():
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


def check_settings(cfg, runs, settings):
    """``cfg`` or, with per-run ``settings`` (a LearnConfig per run, ``runs`` of them), the job's
    :func:`job_config`; the number of records the job makes. ValueError when they do not fit."""
    if settings is None:
        return cfg, runs * cfg.episodes
    if len(settings) != runs:
        raise ValueError(f"{len(settings)} run settings for a job of {runs} runs")
    return job_config(settings), sum(c.episodes for c in settings)


def learn_eight_amaranth(grid, cfg, q_init=None, ready=None, runs=AGENTS, tables_ready=None, settings=None):
    """One eight-learner job of ``runs`` runs in ``amaranth.sim``: ``(list of LearnResult, cycles)``
    (module docstring). ``ready`` is the records consumer's (None: always ready), ``tables_ready``
    the table rows' (None: as ``ready``), each a probability, a pattern or a function of the cycle;
    ``settings`` a LearnConfig per run (per-run settings, docs/spec.md 9.7; ``cfg`` is then ignored)."""
    check_runs(runs)
    cfg, n_records = check_settings(cfg, runs, settings)
    dut = build(grid, cfg, q_init, settings)
    ready_fn = ready_function(ready)
    tables_fn = ready_fn if tables_ready is None else ready_function(tables_ready)
    out = {}

    async def testbench(ctx):
        await start_run(ctx, dut, grid, cfg, 1 if ready_fn is None else int(bool(ready_fn(0))), runs, settings)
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
                                   f"({len(records)} of {n_records} records)")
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
    if len(out["records"]) != n_records:
        raise RuntimeError(f"amaranth eight-learner simulation: {len(out['records'])} records for "
                           f"{n_records} episodes")
    if runs == AGENTS:
        if out["rows"]:
            raise RuntimeError("amaranth eight-learner simulation: table rows drained in a job of 8 runs")
        tables, saturated = bank_tables(grid, out["banks"], out["saturated"], cfg.n_actions)
    else:
        tables, saturated = table_rows(grid, out["rows"], cfg.n_actions, runs)
    return split_results(out["records"], tables, saturated, cfg.q_bits), out["cycles"]
