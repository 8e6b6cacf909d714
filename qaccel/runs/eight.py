"""Eight-learner jobs (docs/spec.md section 9.7) on a backend, checked against the model.

Every backend function has the signature ``fn(grid, cfg, q_init=None, runs=8, **options) ->
(list of LearnResult, cycles)``, one :class:`sw.learn.LearnResult` per run in run order
(records carrying the run as ``agent``), ``cycles`` from start to done (None for the model).
"""

import os

from sw.learn import learn_agents, learn_runs

from qaccel.errors import UserError
from qaccel.backends.icarus.eight import learn_agents_iverilog
from qaccel.backends.verilator.eight import learn_agents_verilator
from qaccel.backends.amaranth.eight import learn_interleaved_amaranth
from qaccel.learnconfig import MAX_RUNS
from qaccel.runs.learning import first_learn_difference
from qaccel.record import as_dicts

#: The learners of ``--agents`` other than 1 (the one-learner QLearner).
AGENTS = 8
AGENT_CHOICES = (1, AGENTS)


#: A job of at least this many episodes in all has its model runs shared among the machine's cores.
PARALLEL_EPISODES = 100_000


class ModelRuns:
    """The model runs of a job, started: :meth:`result` waits for them and gives the list of
    :class:`sw.learn.LearnResult` in run order; :meth:`cancel` stops the processes still running.
    ``jobs`` processes share the runs (default: every core for a job of :data:`PARALLEL_EPISODES`
    episodes or more, else none: :meth:`result` then makes them itself); the runs are independent,
    so the results do not depend on it."""

    def __init__(self, grid, cfg, q_init=None, runs=AGENTS, jobs=None):
        if jobs is None:
            jobs = (os.cpu_count() or 1) if runs * cfg.episodes >= PARALLEL_EPISODES else 1
        jobs = max(1, min(jobs, runs))
        self._args, self._parts = (grid, cfg, q_init, runs), []
        if jobs > 1:
            from qaccel.flow.background import Background
            bounds = [runs * i // jobs for i in range(jobs + 1)]
            self._parts = [Background(learn_runs, grid, cfg, q_init, lo, hi) for lo, hi in zip(bounds, bounds[1:])]

    def result(self):
        if not self._parts:
            grid, cfg, q_init, runs = self._args
            return learn_agents(grid, cfg, AGENTS, q_init=q_init, runs=runs)
        return [res for part in self._parts for res in part.result()]

    def cancel(self):
        for part in self._parts:
            part.cancel()


def learn_agents_model(grid, cfg, q_init=None, runs=AGENTS, jobs=None, **options):
    """The model as a backend: ``runs`` :func:`sw.learn.learn` runs, ``(results, None)``
    (:class:`ModelRuns`)."""
    return ModelRuns(grid, cfg, q_init, runs, jobs).result(), None


#: backend name -> function (see the module docstring).
AGENT_BACKENDS = {
    "model": learn_agents_model,
    "amaranth": learn_interleaved_amaranth,
    "iverilog": learn_agents_iverilog,
    "verilator": learn_agents_verilator,
}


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
    if cfg.ecc != "none":
        raise UserError(f"--ecc {cfg.ecc} with --agents {agents}: the eight-learner top has no memory code; "
                        f"use --agents 1")
    if backend not in AGENT_BACKENDS:
        raise UserError(f"--backend {backend} with --agents {agents}: expected one of {', '.join(AGENT_BACKENDS)}")


def learn_agents_on(backend, grid, cfg, q_init=None, **options):
    """An eight-learner job on ``backend`` (``runs=N`` among ``options``, default 8):
    ``(list of LearnResult, cycles)``."""
    if backend not in AGENT_BACKENDS:
        raise UserError(f"--backend {backend} with --agents {AGENTS}: expected one of {', '.join(AGENT_BACKENDS)}")
    return AGENT_BACKENDS[backend](grid, cfg, q_init, **options)


def first_agents_difference(got, want):
    """A sentence naming the first run whose result differs from the model's, and how; or None."""
    if len(got) != len(want):
        return f"backend gave {len(got)} runs, model gives {len(want)}"
    for k, (g, w) in enumerate(zip(got, want)):
        diff = first_learn_difference(g, w)
        if diff:
            return f"run {k}: {diff}"
    return None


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
