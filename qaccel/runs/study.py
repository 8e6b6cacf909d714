"""Studies (docs/spec.md section 12): many independent learning runs and their convergence.

A study is a list of :class:`StudyTask`, one learning run each (a value of the swept parameter and a
seed; a random wall map and a seed; a transfer case and a seed), fanned out by
:func:`qaccel.runs.executor.run_tasks` and gathered into one JSON object (:func:`point`). Each task
measures its run's convergence with :func:`sw.convergence.convergence`: on the model from one run's
trace, on a hardware backend (:func:`qaccel.runs.learning.learn_on`) with one run per checkpoint.
Both give the same tables, so a study's JSON is the same on every backend and every executor.
"""

from dataclasses import asdict, dataclass

import numpy as np

from qaccel.backends.registry import backend as get_backend
from qaccel.errors import UserError
from qaccel.learnconfig import MAX_RUNS, LearnConfig
from qaccel.maps import GridMap, check_cell, random_map
from qaccel.runs.executor import run_tasks
from qaccel.runs.eight import AGENTS, learn_settings_on
from qaccel.runs.learning import learn_on
from qaccel.tiles import Tile
from sw.convergence import checkpoint_config, checkpoints, convergence

#: The swept parameters: name -> (LearnConfig.make keyword, lowest, lowest allowed, highest).
PARAMETERS = {"alpha": ("alpha", 0.0, False, 1.0), "gamma": ("gamma", 0.0, True, 1.0),
              "epsilon-decay": ("epsilon_decay", 0.0, False, 1.0)}
#: Draws of a random wall map before a density is refused (docs/spec.md section 12.2).
MAP_ATTEMPTS = 1000


@dataclass(frozen=True)
class StudyTask:
    """One run of a study: ``cfg`` (a LearnConfig of N episodes) on ``grid`` from ``q_init`` (None:
    zero) on ``backend``, looked at every ``every`` episodes, converged at ``optimal`` / ``q_tol``."""

    backend: str
    grid: GridMap
    cfg: LearnConfig
    every: int
    optimal: float
    q_tol: float
    q_init: object = None


def _hardware(backend):
    """The learner of :func:`sw.convergence.tables_at` for a hardware backend: one learn_on run."""
    return lambda grid, cfg, q_init: learn_on(backend, grid, cfg, q_init)[0]


def run_task(task):
    """The :class:`sw.convergence.Convergence` of one :class:`StudyTask` (a worker's function)."""
    learner = None if task.backend == "model" else _hardware(task.backend)
    return convergence(task.grid, task.cfg, task.every, task.optimal, task.q_tol, task.q_init, learner)


@dataclass(frozen=True)
class EightTask:
    """Runs of a study on the eight-learner top as one job (docs/spec.md 12.2, ``--agents 8``): for each
    of ``cfgs`` every checkpoint k*K is a run of k*K episodes (per-run settings, section 9.7)."""

    backend: str
    grid: GridMap
    cfgs: tuple
    every: int
    optimal: float
    q_tol: float


def run_eight_task(task):
    """The :class:`sw.convergence.Convergence` of each run of an :class:`EightTask`, in order (a worker's
    function): one eight-learner job (or a few) for all their checkpoints."""
    runs = [checkpoint_config(c, k) for c in task.cfgs for k in checkpoints(c.episodes, task.every)]
    tables = iter(learn_settings_on(task.backend, task.grid, runs))
    return [convergence(task.grid, c, task.every, task.optimal, task.q_tol, None,
                        lambda grid, cfg, q_init: next(tables)) for c in task.cfgs]


def run_on_eight(backend, grid, cfgs, every, optimal, q_tol, scheduler, progress, label):
    """:func:`run_eight_task` of ``cfgs`` in tasks of at most 255 runs (one hardware job each, fewer if a
    run has more checkpoints than that): the Convergence of each, in order."""
    per = max(1, MAX_RUNS // len(checkpoints(cfgs[0].episodes, every)))
    tasks = [EightTask(backend, grid, tuple(cfgs[i:i + per]), every, optimal, q_tol) for i in range(0, len(cfgs), per)]
    return [c for part in run_tasks(run_eight_task, tasks, scheduler=scheduler, progress=progress, label=label)
            for c in part]


def check_agents(study, agents):
    """:class:`UserError` naming ``--agents`` unless it is 1, or 8 for a sweep (docs/spec.md 12.2)."""
    if agents not in (1, AGENTS):
        raise UserError(f"--agents {agents}: expected 1 or {AGENTS}")
    if agents == AGENTS and study in ("obstacles", "transfer"):
        raise UserError(f"--agents {AGENTS} with study {study}: its runs differ in "
                        f"{'map' if study == 'obstacles' else 'starting table'}, which an eight-learner job "
                        f"shares; expected --agents 1 (only the sweeps run as one job)")


def check_values(name, values):
    """:class:`UserError` naming ``--values`` unless ``values`` is a non-empty increasing list inside the
    range of parameter ``name`` (:data:`PARAMETERS`)."""
    _, lo, lo_ok, hi = PARAMETERS[name]
    if not values:
        raise UserError("--values: expected a comma-separated list of at least one value")
    if any(b <= a for a, b in zip(values, values[1:])):
        raise UserError(f"--values {','.join(map(str, values))}: expected increasing values")
    for v in values:
        if not ((lo <= v if lo_ok else lo < v) and v <= hi):
            raise UserError(f"--values {v}: expected {lo} {'<=' if lo_ok else '<'} {name} <= {hi}")


def check_seeds(seeds):
    """The seeds 1..``seeds``; :class:`UserError` naming ``--seeds`` unless 1 <= seeds."""
    if seeds < 1:
        raise UserError(f"--seeds {seeds}: expected at least 1 (runs per point, seeded 1, 2, ...)")
    return list(range(1, seeds + 1))


def make_config(learn, **given):
    """The LearnConfig of the study's learn options ``learn`` (LearnConfig.make keywords) with ``given``."""
    return LearnConfig.make(**{**learn, **given})


def check_backend(backend, grid, cfg):
    """What :func:`learn_on` checks, before any task runs (exit 2 for what the backend cannot do)."""
    get_backend(backend, "learn").check("learn", grid, starts=cfg.starts, ties=cfg.ties,
                                        wall_reward=cfg.r_wall != cfg.r_step)


def wall_map(size, density, seed, attempts=MAP_ATTEMPTS):
    """:func:`qaccel.maps.random_map` (size x size, walls ``W`` at ``density``, rng
    ``np.random.default_rng(seed)``); :class:`UserError` naming ``--densities`` when ``attempts``
    draws give no path from S to E."""
    if not 0 <= density < 1:
        raise UserError(f"--densities {density}: expected 0 <= density < 1")
    grid = random_map(size, size, np.random.default_rng(seed), density, obstacle=Tile.W, attempts=attempts)
    if grid is None:
        raise UserError(f"--densities {density}: no {size}x{size} map with a path from S to E in "
                        f"{attempts} draws (seed {seed}); expected a lower density")
    return GridMap(grid.tiles, grid.start, f"walls{size}x{size}_d{density}_s{seed}")


def moved_goal(grid, cell):
    """``grid`` with its goals made ``T`` and ``cell`` (a, b) the one goal (``--move-goal``)."""
    tiles = np.array(grid.tiles)
    tiles[tiles == Tile.E] = Tile.T
    a, b = check_cell(tiles, cell, "--move-goal", "goal")
    if tiles[a, b] == Tile.S:
        raise UserError(f"--move-goal {a},{b}: the map's start; expected a free cell T")
    tiles[a, b] = Tile.E
    return GridMap(tiles, grid.start, f"{grid.name}_goal{a},{b}")


def stats(episodes):
    """mean/min/max over the runs that converged (None where none did) and how many did."""
    done = [e for e in episodes if e is not None]
    return {"mean": sum(done) / len(done) if done else None, "min": min(done, default=None),
            "max": max(done, default=None), "reached": len(done), "runs": len(episodes)}


def point(runs, **fields):
    """One point of a study's JSON: ``fields`` (x, label, ...), its ``runs`` (dicts with ``policy`` and
    ``value``) and their :func:`stats`."""
    return {**fields, "runs": runs, "policy": stats([r["policy"] for r in runs]),
            "value": stats([r["value"] for r in runs])}


def header(study, backend, learn, every, optimal, q_tol, seeds, **more):
    """The fields every study's JSON starts with."""
    opts = {k: asdict(v) if k == "rewards" and not isinstance(v, str) else v for k, v in learn.items()
            if k != "grid"}
    return {"study": study, "backend": backend, "episodes": learn["episodes"], "every": every,
            "checkpoints": [0] + checkpoints(learn["episodes"], every), "optimal": optimal, "q_tol": q_tol,
            "seeds": seeds, "learn": opts, **more}


def sweep(name, values, grid, learn, seeds, every, backend="model", optimal=1.0, q_tol=0.01,
          scheduler=None, progress=True, agents=1):
    """The study of parameter ``name`` (:data:`PARAMETERS`) over ``values`` on ``grid``: one run per
    (value, seed), each ``make_config(learn, name=value, seed=seed)``; ``agents`` 8 runs them all on the
    eight-learner top as one job (:func:`run_on_eight`). Returns the JSON object."""
    check_agents(name, agents)
    check_values(name, values)
    seeds = check_seeds(seeds)
    key = PARAMETERS[name][0]
    tasks = [StudyTask(backend, grid, make_config(learn, grid=grid, **{key: v, "seed": s}), every, optimal, q_tol)
             for v in values for s in seeds]
    checkpoints(learn["episodes"], every)
    check_backend(backend, grid, tasks[0].cfg)
    if agents == AGENTS:
        get_backend(backend, "eight", context=f" with --agents {AGENTS}")
        done = run_on_eight(backend, grid, [t.cfg for t in tasks], every, optimal, q_tol, scheduler, progress,
                            f"study {name} (eight learners)")
    else:
        done = run_tasks(run_task, tasks, scheduler=scheduler, progress=progress, label=f"study {name}")
    points = []
    for i, v in enumerate(values):
        runs = [{"seed": s, **done[i * len(seeds) + j].as_json()} for j, s in enumerate(seeds)]
        points.append(point(runs, x=v, label=f"{name} {v}"))
    more = {"agents": agents} if agents != 1 else {}
    return {**header(name, backend, learn, every, optimal, q_tol, seeds, parameter=name, map=grid.name, **more),
            "points": points}


def obstacles(size, densities, learn, seeds, every, backend="model", optimal=1.0, q_tol=0.01,
              scheduler=None, progress=True):
    """The study of random wall maps (:func:`wall_map`) of ``size`` at each of ``densities``: one run
    per (density, seed), map and learning seeded alike; x of a point is its maps' mean number of walls."""
    if not densities or any(b <= a for a, b in zip(densities, densities[1:])):
        raise UserError(f"--densities {','.join(map(str, densities))}: expected a non-empty increasing list")
    seeds = check_seeds(seeds)
    checkpoints(learn["episodes"], every)
    maps = [[wall_map(size, d, s) for s in seeds] for d in densities]
    tasks = []
    for row in maps:
        for g, s in zip(row, seeds):
            cfg = make_config(learn, seed=s, grid=g)
            check_backend(backend, g, cfg)
            tasks.append(StudyTask(backend, g, cfg, every, optimal, q_tol))
    done = run_tasks(run_task, tasks, scheduler=scheduler, progress=progress, label="study obstacles")
    points = []
    for i, (d, row) in enumerate(zip(densities, maps)):
        walls = [int(np.sum(g.tiles == Tile.W)) for g in row]
        runs = [{"seed": s, "walls": w, "map": g.letters(), **done[i * len(seeds) + j].as_json()}
                for j, (s, w, g) in enumerate(zip(seeds, walls, row))]
        points.append(point(runs, x=sum(walls) / len(walls), density=d, label=f"density {d}"))
    return {**header("obstacles", backend, learn, every, optimal, q_tol, seeds, size=size), "points": points}


def transfer(grid, target, learn, seeds, every, backend="model", optimal=1.0, q_tol=0.01,
             scheduler=None, progress=True):
    """Learning on ``target`` from the table learned on ``grid`` (same seed, N episodes) against from
    zero: two points, x 0 (from zero) and 1 (transferred), and ``source``, the runs on ``grid``."""
    seeds = check_seeds(seeds)
    if target.tiles.shape != grid.tiles.shape:
        raise UserError(f"--to {target.name}: the map is {target.rows}x{target.cols}; expected the size of "
                        f"--map {grid.name}, {grid.rows}x{grid.cols} (the table is carried over)")
    checkpoints(learn["episodes"], every)
    cfgs = [make_config(learn, seed=s, grid=grid) for s in seeds]
    for g in (grid, target):
        check_backend(backend, g, cfgs[0])
    label = "study transfer"
    first = run_tasks(run_task, [StudyTask(backend, grid, c, every, optimal, q_tol) for c in cfgs],
                      scheduler=scheduler, progress=progress, label=label)
    tasks = ([StudyTask(backend, target, c, every, optimal, q_tol) for c in cfgs]
             + [StudyTask(backend, target, c, every, optimal, q_tol, r.final) for c, r in zip(cfgs, first)])
    done = run_tasks(run_task, tasks, scheduler=scheduler, progress=progress, label=label)
    n = len(seeds)
    points = [point([{"seed": s, **done[k * n + j].as_json()} for j, s in enumerate(seeds)], x=k, label=lab)
              for k, lab in enumerate(("from zero", f"from the table of {grid.name}"))]
    source = point([{"seed": s, **r.as_json()} for s, r in zip(seeds, first)], x=None, label=grid.name)
    return {**header("transfer", backend, learn, every, optimal, q_tol, seeds, map=grid.name, to=target.name),
            "source": source, "points": points}

