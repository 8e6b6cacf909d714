"""Running a packed policy on one of the backends and checking it against the model.

Backends (docs/spec.md section 8): ``model`` (the software reference, :mod:`sw.model`),
``amaranth`` (the gateware in ``amaranth.sim``), ``iverilog`` (the generated
Verilog under Icarus) and ``gate`` (the OSU018-mapped netlist under Icarus).
Each returns the docs/spec.md section 5 records and ``cycles`` (clock cycles from start
to done; None for the model).
"""

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from sw.model import run as model_run

from qaccel.errors import UserError
from qaccel.pack import pack
from qaccel.prng import agent_seed
from qaccel.record import as_dicts
from qaccel.backends.amaranth.inference import simulate_amaranth
from qaccel.backends.icarus.inference import gate_netlist, simulate_gate, simulate_iverilog
from qaccel.backends.verilator.inference import simulate_verilator

#: backend name -> function ``(image, start, run, **options) -> (records, cycles)``; None for the model.
BACKENDS = {
    "model": None,
    "amaranth": simulate_amaranth,
    "iverilog": simulate_iverilog,
    "gate": simulate_gate,
    "verilator": simulate_verilator,
}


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


def run_model(grid, q, run):
    """The reference model's records for ``run`` (a RunConfig); with two agents, agent 0's then
    agent 1's, each a one-agent run with its seed (docs/spec.md section 4.3)."""
    out = []
    for agent in range(run.agents):
        recs = model_run(grid, q, run.episodes, run.max_steps, run.epsilon, agent_seed(run.seed, agent),
                         run.slippery)
        out += [replace(r, agent=agent) for r in recs]
    return out


def simulate(backend, grid, q, run, image=None, **options):
    """Run ``backend`` on ``grid`` with the greedy policy of ``q`` under ``run`` (a RunConfig).

    ``image`` is the packed ``pack(grid, q)`` (packed here if not given);
    ``options`` go to the backend's function. The ``gate`` backend takes the
    netlist to run as ``netlist=``; without one the accelerator is synthesised
    first (:func:`qaccel.backends.icarus.inference.gate_netlist`, a few minutes), into
    ``workdir/synth`` or a temporary folder.
    """
    if backend == "model":
        return SimResult(run_model(grid, q, run), None, "model")
    fn = BACKENDS[backend]
    image = image or pack(grid, q)
    status = None
    if run.ecc != "none":
        status = options["status"] = {}
    if backend == "gate" and options.get("netlist") is None:
        with tempfile.TemporaryDirectory(prefix="qaccel-gate-synth-") as tmp:
            where = Path(options["workdir"]) / "synth" if options.get("workdir") else Path(tmp)
            options["netlist"] = gate_netlist(image, run, where, liberty=options.pop("liberty", None))
            records, cycles = fn(image, grid.start, run, **options)
    else:
        records, cycles = fn(image, grid.start, run, **options)
    return SimResult(records, cycles, backend, None if status is None else {"mode": run.ecc, **status})


def first_difference(got, want):
    """A sentence naming the first record where ``got`` differs from ``want``, or None."""
    for i, (g, w) in enumerate(zip(got, want)):
        if g != w:
            return f"record {i} differs: backend gave {g.as_dict()}, model gives {w.as_dict()}"
    if len(got) != len(want):
        return f"backend gave {len(got)} records, model gives {len(want)}"
    return None
