"""``qaccel learn``'s run (docs/spec.md sections 9 and 9.7): one learner or the eight-learner top on a
backend, compared with the model, as one :class:`~qaccel.runs.learning.LearnJob`."""

from pathlib import Path

from qaccel.errors import UserError
from qaccel.backends.learners import LEARNERS, choose_learner
from qaccel.runs.eight import check_agents, eight_job
from qaccel.runs.learning import LearnJob, first_learn_difference, learn_on


#: The backends that run the pipelined learner's single-port form (its RTL, and its netlist on gate).
SINGLE_PORT_BACKENDS = ("amaranth", "iverilog", "verilator", "gate")


def learn_job(backend, grid, cfg, q_init=None, agents=1, netlist=None, runs=None, check=True, learner=None,
              single_port=False):
    """``qaccel learn``: the checked LearnConfig ``cfg`` on ``grid`` from ``q_init`` (integers, or None)
    on ``backend`` with ``agents`` learners (1, or 8: a job of ``runs`` runs, default 8), the gate
    backend on the flat netlist ``netlist`` (None: synthesised first), the single learner ``learner``
    (:data:`qaccel.backends.learners.LEARNERS`; the pipelined one in its single-port form with
    ``single_port``, docs/spec.md 9.9); unless ``check`` is False a hardware backend is compared
    with the model. ``learner`` None: the pipelined learner wherever it runs the run, else the classic one
    (:func:`~qaccel.backends.learners.choose_learner`; the model runs no learner, the eight learners are their
    own design). A :class:`LearnJob` (its ``learner`` the one that ran); a combination the run does not do
    is a :class:`~qaccel.errors.UserError` naming the flag (exit 2)."""
    check_agents(agents, cfg, backend, runs, q_init)
    if learner is None and agents == 1 and backend != "model":
        learner = "pipelined" if single_port else choose_learner(grid, cfg, backend)
    if learner is not None and learner not in LEARNERS:
        raise UserError(f"--learner {learner}: expected one of {', '.join(LEARNERS)}")
    if single_port and (learner != "pipelined" or agents != 1):
        raise UserError("--single-port: a form of the pipelined learner (docs/spec.md 9.9); give --learner pipelined "
                        "and --agents 1")
    if single_port and backend not in SINGLE_PORT_BACKENDS:
        raise UserError(f"--single-port with --backend {backend}: a form of the learner's design (docs/spec.md "
                        f"9.9); give --backend "
                        f"{', '.join(SINGLE_PORT_BACKENDS[:-1])} or {SINGLE_PORT_BACKENDS[-1]}")
    if agents != 1:
        if learner not in (None, "classic"):
            raise UserError(f"--learner {learner} with --agents {agents}: the eight learners are one design "
                            f"(docs/spec.md 9.7); use --agents 1")
        if netlist is not None:
            raise UserError(f"--netlist {netlist}: only with --backend gate and --agents 1")
        return eight_job(backend, grid, cfg, q_init, runs=runs, check=check)
    if cfg.ecc != "none" and backend == "model":
        raise UserError(f"--ecc {cfg.ecc}: the model has no memories to protect; give a hardware --backend")
    options = {"learner": learner}
    if single_port:
        options["single_port"] = True
    if netlist is not None:
        if backend != "gate":
            raise UserError(f"--netlist {netlist}: only with --backend gate")
        if not Path(netlist).is_file():
            raise UserError(f"--netlist {netlist}: no such file")
        options["netlist"] = netlist
    result, cycles = learn_on(backend, grid, cfg, q_init, **options)
    checked = backend != "model" and check
    diff = first_learn_difference(result, learn_on("model", grid, cfg, q_init)[0]) if checked else None
    return LearnJob(backend, 1, [result], cycles, checked, diff, learner=learner)
