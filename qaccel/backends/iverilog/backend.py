"""The ``iverilog`` and ``gate`` backends: the generated Verilog, or the OSU018-mapped netlist with the
cell models, under Icarus Verilog."""

import tempfile
from pathlib import Path

from gateware.learn.eight import AGENTS
from qaccel.backends.base import Backend
from qaccel.backends.iverilog.eight import learn_eight_iverilog
from qaccel.backends.iverilog.inference import gate_netlist, simulate_gate, simulate_iverilog
from qaccel.backends.iverilog.learner import learn_gate, learn_iverilog, learner_netlist


class IverilogBackend(Backend):
    """The generated Verilog under Icarus (:mod:`qaccel.backends.base` for the kinds)."""

    name = "iverilog"

    def inference(self, grid, q, image, run, **options):
        return simulate_iverilog(image, grid.start, run, **options)

    def learn(self, grid, cfg, q_init=None, **options):
        return learn_iverilog(grid, cfg, q_init=q_init, **options)

    def eight(self, grid, cfg, q_init=None, runs=AGENTS, **options):
        return learn_eight_iverilog(grid, cfg, q_init, runs=runs, **options)


def _synthesised(options, prefix, make):
    """Run ``make(where)`` into ``workdir/synth`` (``options["workdir"]``) or a temporary folder and
    call the continuation it returns: the netlist is synthesised first when ``netlist=`` is not given."""
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        where = Path(options["workdir"]) / "synth" if options.get("workdir") else Path(tmp)
        return make(where)


class GateBackend(Backend):
    """The synthesised OSU018 netlist with the cell models under Icarus. Both kinds take the flat
    netlist as ``netlist=``; without one the design is synthesised first (minutes), into
    ``workdir/synth`` or a temporary folder."""

    name = "gate"

    def inference(self, grid, q, image, run, netlist=None, liberty=None, **options):
        if netlist is not None:
            return simulate_gate(image, grid.start, run, netlist=netlist, **options)
        return _synthesised(options, "qaccel-gate-synth-", lambda where: simulate_gate(
            image, grid.start, run, netlist=gate_netlist(image, run, where, liberty=liberty), **options))

    def learn(self, grid, cfg, q_init=None, netlist=None, liberty=None, **options):
        if netlist is not None:
            return learn_gate(grid, cfg, q_init=q_init, netlist=netlist, **options)
        return _synthesised(options, "qaccel-learn-gate-synth-", lambda where: learn_gate(
            grid, cfg, q_init=q_init, netlist=learner_netlist(grid, cfg, where, liberty=liberty), **options))
