"""On-chip learning runs on a backend, and checking a hardware backend against the model (docs/spec.md section 9).

Every backend of :data:`qaccel.backends.registry.BACKENDS` that serves the kind ``learn``:
``model`` (the fixed-point software model, :func:`sw.learn.learn`), ``amaranth`` (the learner
gateware in ``amaranth.sim``), ``iverilog`` (its Verilog under Icarus), ``gate`` (the synthesised
netlist under Icarus) and ``verilator``. Each backend's ``learn`` has the signature
``learn(grid, cfg, q_init=None, **options) -> (LearnResult, cycles)`` with ``cfg`` a
:class:`qaccel.learnconfig.LearnConfig`, ``q_init`` the starting table of
integers (or None), and ``cycles`` the clock cycles from start to done, the
read-back excluded (None for the model). :func:`qaccel.runs.job.learn_job` is ``qaccel learn``'s run: one learner or
the eight (:mod:`qaccel.runs.eight`), checked against the model.
"""

from dataclasses import dataclass

from qaccel.backends.registry import backend as get_backend
from qaccel.record import as_dicts
from qaccel.runs.compare import first_learn_difference  # noqa: F401  (re-exported: the learning kind's check)


def learn_on(backend, grid, cfg, q_init=None, **options):
    """Run a learning run on ``backend``: ``(LearnResult, cycles)``. The ``gate`` backend takes the
    learner's flat netlist as ``netlist=``; without one the learner is synthesised first (minutes)."""
    b = get_backend(backend, "learn")
    b.check("learn", grid, starts=cfg.starts, ties=cfg.ties, wall_reward=cfg.r_wall != cfg.r_step)
    return b.learn(grid, cfg, q_init=q_init, **options)


@dataclass
class LearnJob:
    """A learning run checked against the model (``qaccel learn``).

    ``results``: one :class:`sw.learn.LearnResult` (``agents`` 1) or one per run of the eight-learner
    job; ``cycles`` from start to done (None for the model); ``checked``: compared with the model;
    ``difference``: the first difference from the model's run, or None (equal, or not compared);
    ``learner``: the single learner that ran (:data:`qaccel.backends.learners.LEARNERS`; None for the model
    unless one was named, and for the eight learners).
    """

    backend: str
    agents: int
    results: list
    cycles: object
    checked: bool
    difference: str = None
    learner: str = None

    @property
    def result(self):
        """The one learner's LearnResult (run 0 of an eight-learner job)."""
        return self.results[0]


def as_json(result, cycles, backend):
    """The ``qaccel learn --json`` object (docs/spec.md section 9.4; ``ecc`` with a memory code, 10.3)."""
    ecc = getattr(result, "ecc", None)
    out = {"episodes": as_dicts(result.records, ecc=ecc is not None), "q": [[int(v) for v in row] for row in result.q],
           "policy": [int(w) for w in result.policy], "saturated": bool(result.saturated),
           "cycles": cycles, "backend": backend}
    if ecc is not None:
        out["ecc"] = {**ecc, "marked_episodes": [r.episode for r in result.records if r.ecc_error]}
    return out
