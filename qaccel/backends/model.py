"""The ``model`` backend: the software reference models as a simulator backend.

Inference is :func:`sw.model.run` (docs/spec.md section 4), learning :func:`sw.learn.learn`
(section 9; double Q-learning :func:`sw.double.learn_double`, 9.10), an eight-learner job one :func:`sw.learn.learn` run per queued run (section 9.7),
shared among the machine's cores for long jobs (:class:`ModelRuns`), the greedy paths of section
11.4 one :func:`sw.paths.episode` per start. The model has no clock: ``cycles`` is None.
"""

import os
from dataclasses import replace

import numpy as np

from sw.double import learn_double
from sw.lagged import learn_lagged
from sw.learn import learn, learn_eight, learn_runs, learn_settings
from sw.model import run as model_run
from sw.paths import episode

from gateware.learn.eight import AGENTS
from qaccel.background import Background
from qaccel.backends.base import FEATURES, KINDS, Backend
from qaccel.maps.grid import MAX_SIDE
from qaccel.prng import agent_seed
from qaccel.word import unpack_word

def run_model(grid, q, run):
    """The reference model's records for ``run`` (a RunConfig); with two agents, agent 0's then
    agent 1's, each a one-agent run with its seed (docs/spec.md section 4.3)."""
    out = []
    for agent in range(run.agents):
        recs = model_run(grid, q, run.episodes, run.max_steps, run.epsilon, agent_seed(run.seed, agent),
                         run.slippery, starts=run.starts)
        out += [replace(r, agent=agent) for r in recs]
    return out


def image_table(grid, image):
    """A table whose greedy action in every cell is the action of the policy word ``image`` (a
    :class:`qaccel.pack.Image`) holds for it: 1 there, 0 elsewhere."""
    q = np.zeros((grid.n_states, image.n_actions))
    for a in range(grid.rows):
        for b in range(grid.cols):
            action, _ = unpack_word(image.policy[image.memmap.address(a, b)], image.value_bits)
            q[grid.state(a, b), action] = 1
    return q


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
            bounds = [runs * i // jobs for i in range(jobs + 1)]
            self._parts = [Background(learn_runs, grid, cfg, q_init, lo, hi) for lo, hi in zip(bounds, bounds[1:])]

    def result(self):
        if not self._parts:
            grid, cfg, q_init, runs = self._args
            return learn_eight(grid, cfg, AGENTS, q_init=q_init, runs=runs)
        return [res for part in self._parts for res in part.result()]

    def cancel(self):
        for part in self._parts:
            part.cancel()


class ModelBackend(Backend):
    """The reference models (module docstring)."""

    name = "model"
    max_side = MAX_SIDE
    features = {kind: frozenset(FEATURES) for kind in KINDS}

    def inference(self, grid, q, image, run, **options):
        """The model's records of ``run`` on ``grid`` with the greedy policy of ``q`` (it runs on the
        table, not on the packed ``image``)."""
        return run_model(grid, q, run), None

    def learn(self, grid, cfg, q_init=None, learner=None, **options):
        """``(sw.learn.learn(...), None)``, or with ``cfg.lag`` > 0 ``sw.lagged.learn_lagged`` (docs/spec.md
        9.8), with ``cfg.algo`` "double" ``sw.double.learn_double`` (9.10); ``learner`` (which hardware learner) does not change what the model computes."""
        if cfg.algo == "double":
            return learn_double(grid, cfg, q_init=q_init, **options), None
        if cfg.lag:
            return learn_lagged(grid, cfg, q_init=q_init, lag=cfg.lag, **options), None
        return learn(grid, cfg, q_init=q_init, **options), None

    def eight(self, grid, cfg, q_init=None, runs=AGENTS, jobs=None, settings=None, **options):
        """``runs`` :func:`sw.learn.learn` runs, ``(results, None)`` (:class:`ModelRuns`); with per-run
        ``settings`` (a LearnConfig per run) :func:`sw.learn.learn_settings`."""
        if settings is not None:
            if len(settings) != runs:
                raise ValueError(f"{len(settings)} run settings for a job of {runs} runs")
            return learn_settings(grid, settings, q_init), None
        return ModelRuns(grid, cfg, q_init, runs, jobs).result(), None

    def paths(self, grid, image, run, starts, q=None, **options):
        """``[(record, cells)]``: per cell of ``starts`` one greedy episode of at most ``run.max_steps``
        steps (:func:`sw.paths.episode`; like the hardware, it does not stop at a loop), on the table
        ``q`` when given (as :meth:`inference` runs on the table), else on the packed ``image``'s actions."""
        table = image_table(grid, image) if q is None else q
        return [episode(grid, table, start, run.max_steps) for start in starts]
