"""Running a packed policy on a backend (docs/spec.md section 8) and checking it against the model.

Every backend of :data:`qaccel.backends.registry.BACKENDS` that serves the kind ``inference``:
``model`` (the software reference, :mod:`sw.model`), ``amaranth`` (the gateware in ``amaranth.sim``),
``iverilog`` (the generated Verilog under Icarus), ``gate`` (the OSU018-mapped netlist under Icarus)
and ``verilator``. Each gives the docs/spec.md section 5 records and ``cycles`` (clock cycles from
start to done; None for the model).
"""

from dataclasses import dataclass

from qaccel.backends.model import run_model
from qaccel.backends.registry import backend as get_backend
from qaccel.errors import UserError
from qaccel.pack import pack
from qaccel.record import as_dicts
from qaccel.runs.compare import first_difference

__all__ = ["BackendMismatch", "SimResult", "first_difference", "run_model", "sim_job", "simulate"]


class BackendMismatch(UserError):
    """A hardware backend gave records other than the model's (exit status 1, docs/spec.md section 8).

    Raised after the report that records the difference was written; ``report`` is that report.
    """

    exit_status = 1

    def __init__(self, message, report=None):
        super().__init__(message)
        self.report = report


@dataclass
class SimResult:
    records: list
    cycles: object  # int, or None for the model
    backend: str
    ecc: dict = None  # a design with a memory code: {"mode", "corrected", "detected", "error"} (section 10.3)
    checked: bool = False  # compared with the model (sim_job)
    difference: str = None  # then the first difference, or None: equal

    def as_json(self):
        agents = any(r.agent for r in self.records)
        out = {"episodes": as_dicts(self.records, agent=agents, ecc=self.ecc is not None), "cycles": self.cycles,
               "backend": self.backend}
        if self.ecc is not None:
            out["ecc"] = {**self.ecc, "marked_episodes": [r.episode for r in self.records if r.ecc_error]}
        return out

    def ecc_summary(self):
        """``ECC (MODE): N corrected, M uncorrectable uses; error flag F`` (docs/spec.md section 10.3), or None."""
        if self.ecc is None:
            return None
        e = self.ecc
        marked = sum(r.ecc_error for r in self.records)
        return (f"ECC ({e['mode']}): {e['corrected']} corrected, {e['detected']} uncorrectable uses; "
                f"error flag {e['error']}" + (f"; {marked} episodes marked" if marked else ""))


def simulate(backend, grid, q, run, image=None, **options):
    """Run ``backend`` on ``grid`` with the greedy policy of ``q`` under ``run`` (a RunConfig).

    ``image`` is the packed ``pack(grid, q)`` (packed here if not given); ``options`` go to the
    backend (the ``gate`` backend takes its netlist as ``netlist=``, else it synthesises one first).
    """
    b = get_backend(backend, "inference")
    b.check("inference", grid, starts=run.starts)
    if backend != "model":
        image = image or pack(grid, q)
    status = None
    if run.ecc != "none" and backend != "model":
        status = options["status"] = {}
    records, cycles = b.inference(grid, q, image, run, **options)
    return SimResult(records, cycles, backend, None if status is None else {"mode": run.ecc, **status})


def sim_job(backend, grid, q, run, check=True, **options):
    """``qaccel sim``: :func:`simulate` and, on a hardware backend unless ``check`` is False, the
    records compared with the model's: the SimResult with ``checked`` and ``difference`` set."""
    result = simulate(backend, grid, q, run, **options)
    if backend != "model" and check:
        result.checked = True
        result.difference = first_difference(result.records, run_model(grid, q, run))
    return result
