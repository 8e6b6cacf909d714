"""Eight-learner runs (docs/spec.md section 9.7) on a backend, checked against the model.

Every backend function has the signature ``fn(grid, cfg, q_init=None, **options) ->
(list of LearnResult, cycles)``, one :class:`sw.learn.LearnResult` per learner in learner
order (records carrying ``agent``), ``cycles`` from start to done (None for the model).
"""

from sw.learn import learn_agents

from .errors import UserError
from .learn_agents_iverilog import learn_agents_iverilog
from .learn_agents_verilator import learn_agents_verilator
from .learn_interleaved import learn_interleaved_amaranth
from .learning import first_learn_difference
from .record import as_dicts

#: The learners of ``--agents`` other than 1 (the one-learner QLearner).
AGENTS = 8
AGENT_CHOICES = (1, AGENTS)


def learn_agents_model(grid, cfg, q_init=None, **options):
    """The model as a backend: eight :func:`sw.learn.learn` runs, ``(results, None)``."""
    return learn_agents(grid, cfg, AGENTS, q_init=q_init), None


#: backend name -> function (see the module docstring).
AGENT_BACKENDS = {
    "model": learn_agents_model,
    "amaranth": learn_interleaved_amaranth,
    "iverilog": learn_agents_iverilog,
    "verilator": learn_agents_verilator,
}


def check_agents(agents, cfg, backend):
    """Refuse what the eight-learner top does not do (docs/spec.md section 9.7), naming the flag."""
    if agents not in AGENT_CHOICES:
        raise UserError(f"--agents {agents}: expected 1 or {AGENTS}")
    if agents == 1:
        return
    if cfg.ecc != "none":
        raise UserError(f"--ecc {cfg.ecc} with --agents {agents}: the eight-learner top has no memory code; "
                        f"use --agents 1")
    if backend not in AGENT_BACKENDS:
        raise UserError(f"--backend {backend} with --agents {agents}: expected one of {', '.join(AGENT_BACKENDS)}")


def learn_agents_on(backend, grid, cfg, q_init=None, **options):
    """An eight-learner run on ``backend``: ``(list of LearnResult, cycles)``."""
    if backend not in AGENT_BACKENDS:
        raise UserError(f"--backend {backend} with --agents {AGENTS}: expected one of {', '.join(AGENT_BACKENDS)}")
    return AGENT_BACKENDS[backend](grid, cfg, q_init, **options)


def first_agents_difference(got, want):
    """A sentence naming the first learner whose result differs from the model's, and how; or None."""
    if len(got) != len(want):
        return f"backend gave {len(got)} learners, model gives {len(want)}"
    for k, (g, w) in enumerate(zip(got, want)):
        diff = first_learn_difference(g, w)
        if diff:
            return f"learner {k}: {diff}"
    return None


def updates_per_cycle(results, cycles):
    """Updates (one per step) of all learners per clock cycle of the run, or None without cycles."""
    return None if not cycles else sum(r.steps for r in results) / cycles


def agents_json(results, cycles, backend):
    """The ``qaccel learn --agents 8 --json`` object (docs/spec.md section 9.7)."""
    records = [r for res in results for r in res.records]
    return {"agents": len(results), "episodes": as_dicts(records, agent=True),
            "q": [[[int(v) for v in row] for row in res.q] for res in results],
            "policy": [[int(w) for w in res.policy] for res in results],
            "saturated": [bool(res.saturated) for res in results], "cycles": cycles, "backend": backend}
