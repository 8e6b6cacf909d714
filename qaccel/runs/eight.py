"""Eight-learner jobs (docs/spec.md section 9.7) on a backend, checked against the model.

Every backend of :data:`qaccel.backends.registry.BACKENDS` that serves the kind ``eight``
(model, amaranth, iverilog, verilator) has ``eight(grid, cfg, q_init=None, runs=8, **options) ->
(list of LearnResult, cycles)``, one :class:`sw.learn.LearnResult` per run in run order (records
carrying the run as ``agent``), ``cycles`` from start to done (None for the model).
"""

from dataclasses import replace

from gateware.learn.eight import AGENTS
from qaccel.backends.model import ModelRuns
from qaccel.backends.registry import backend as get_backend
from qaccel.errors import UserError
from qaccel.learnconfig import MAX_RUNS
from qaccel.record import as_dicts
from qaccel.runs.learning import LearnJob
from qaccel.runs.compare import first_agents_difference

__all__ = ["AGENTS", "AGENT_CHOICES", "ModelRuns", "agents_json", "check_agents", "eight_job",
           "first_agents_difference", "learn_eight_on", "learn_settings_on", "updates_per_cycle"]

#: ``--agents``: the one learner (QLearner) or the eight-learner top.
AGENT_CHOICES = (1, AGENTS)


def check_agents(agents, cfg, backend, runs=None, q_init=None):
    """Refuse what the eight-learner top does not do (docs/spec.md section 9.7), naming the flag;
    ``runs`` is ``--runs`` (None: not given)."""
    if agents not in AGENT_CHOICES:
        raise UserError(f"--agents {agents}: expected 1 or {AGENTS}")
    if agents == 1:
        if runs is not None:
            raise UserError(f"--runs {runs}: only with --agents {AGENTS} (the one learner makes one run)")
        return
    if runs is not None and not AGENTS <= runs <= MAX_RUNS:
        raise UserError(f"--runs {runs}: expected {AGENTS}..{MAX_RUNS} (runs of the eight learners' queue)")
    if runs is not None and runs > AGENTS and q_init is not None:
        raise UserError(f"--qtable-init with --runs {runs}: the queue starts runs 8 and later on a cleared (all-zero) "
                        f"bank; give --runs {AGENTS} or no --qtable-init")
    if cfg.lag:
        raise UserError(f"--lag {cfg.lag} with --agents {agents}: each of the eight learners is exact "
                        f"(docs/spec.md 9.7); use --agents 1")
    if cfg.ecc != "none":
        raise UserError(f"--ecc {cfg.ecc} with --agents {agents}: the eight-learner top has no memory code; "
                        f"use --agents 1")
    if cfg.algo == "double":
        raise UserError(f"--algo double with --agents {agents}: the eight learners run Q-learning or SARSA "
                        f"(docs/spec.md 9.10); use --agents 1")
    get_backend(backend, "eight", context=f" with --agents {agents}")


def learn_eight_on(backend, grid, cfg, q_init=None, **options):
    """An eight-learner job on ``backend`` (``runs=N`` among ``options``, default 8):
    ``(list of LearnResult, cycles)``."""
    b = get_backend(backend, "eight", context=f" with --agents {AGENTS}")
    b.check("eight", grid, starts=cfg.starts, ties=cfg.ties, wall_reward=cfg.r_wall != cfg.r_step)
    return b.eight(grid, cfg, q_init, **options)


def settings_jobs(settings):
    """The jobs of a list of per-run settings (docs/spec.md 9.7): ``[(first, chunk)]``, chunks of at most
    MAX_RUNS runs, each padded to AGENTS with copies of its last run (only the first ``len``
    results of a padded job are the list's)."""
    out = []
    for first in range(0, len(settings), MAX_RUNS):
        chunk = list(settings[first:first + MAX_RUNS])
        out.append((first, chunk + [chunk[-1]] * (AGENTS - len(chunk))))
    return out


def learn_settings_on(backend, grid, settings, q_init=None, cycles_out=None):
    """Runs of per-run ``settings`` (a list of LearnConfig) on the eight-learner top of ``backend``, as few
    jobs as MAX_RUNS allows (:func:`settings_jobs`): one LearnResult per setting, in order, run j's
    records carrying j as ``agent``. ``cycles_out``, a list, gets each job's cycles (None: model).
    ``q_init`` is refused (ValueError) for a job of more than AGENTS runs, as by ``--runs``."""
    b = get_backend(backend, "eight", context=f" with --agents {AGENTS}")
    if not settings:
        return []
    c = settings[0]      # the fields a job shares (job_config refuses runs that differ in them)
    b.check("eight", grid, starts="random" if any(x.starts == "random" for x in settings) else "fixed",
            ties=c.ties, wall_reward=c.r_wall != c.r_step)
    out = []
    for first, chunk in settings_jobs(settings):
        if q_init is not None and len(chunk) > AGENTS:
            raise ValueError(f"a starting table with a job of {len(chunk)} runs: runs {AGENTS} and later start "
                             f"on a cleared bank (docs/spec.md 9.7)")
        results, cycles = b.eight(grid, None, q_init, runs=len(chunk), settings=chunk)
        if cycles_out is not None:
            cycles_out.append(cycles)
        n = min(len(settings) - first, len(chunk))
        for j, res in enumerate(results[:n]):
            res.records = [replace(r, agent=first + j) for r in res.records]
            out.append(res)
    return out


def eight_job(backend, grid, cfg, q_init=None, runs=None, check=True):
    """``qaccel learn --agents 8``: a job of ``runs`` runs (None: 8) on ``backend``, unless ``check`` is
    False compared with the model's job on a hardware backend; a
    :class:`~qaccel.runs.learning.LearnJob` (the options checked first by :func:`check_agents`)."""
    runs = AGENTS if runs is None else runs
    results, cycles = learn_eight_on(backend, grid, cfg, q_init, runs=runs)
    checked = backend != "model" and check
    diff = None
    if checked:
        diff = first_agents_difference(results, learn_eight_on("model", grid, cfg, q_init, runs=runs)[0])
    return LearnJob(backend, AGENTS, results, cycles, checked, diff)


def updates_per_cycle(results, cycles):
    """Updates (one per step) of all runs per clock cycle of the job, or None without cycles."""
    return None if not cycles else sum(r.steps for r in results) / cycles


def agents_json(results, cycles, backend):
    """The ``qaccel learn --agents 8 --json`` object (docs/spec.md section 9.7)."""
    records = [r for res in results for r in res.records]
    return {"agents": AGENTS, "runs": len(results), "episodes": as_dicts(records, agent=True),
            "q": [[[int(v) for v in row] for row in res.q] for res in results],
            "policy": [[int(w) for w in res.policy] for res in results],
            "saturated": [bool(res.saturated) for res in results], "cycles": cycles, "backend": backend}
