"""The ``iverilog`` and ``gate`` backends: the generated Verilog, or the OSU018-mapped netlist with the
cell models, under Icarus Verilog."""

import tempfile
from contextlib import contextmanager
from functools import partial
from pathlib import Path

from gateware.learn.eight import AGENTS
from qaccel.backends.base import Backend
from qaccel.backends.amaranth.eight import EIGHT_FEATURES
from qaccel.backends.iverilog.eight import learn_eight_iverilog
from qaccel.backends.iverilog.inference import gate_netlist, simulate_gate, simulate_iverilog
from qaccel.backends.iverilog.learner import learn_gate, learn_iverilog, learner_netlist
from qaccel.backends.amaranth.learner import LEARN_FEATURES
from qaccel.backends.iverilog.paths import paths_gate, paths_iverilog
from qaccel.backends.tops import INFERENCE_FEATURES, run_start
from qaccel.backends.learners import check_learner
from qaccel.backends.iverilog.double import learn_double_iverilog
from qaccel.backends.iverilog.pipelined_gate import learn_pipelined_gate, pipelined_netlist
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog


class IverilogBackend(Backend):
    """The generated Verilog under Icarus (:mod:`qaccel.backends.base` for the kinds)."""

    name = "iverilog"
    features = {**INFERENCE_FEATURES, "learn": LEARN_FEATURES, "eight": EIGHT_FEATURES}  # docs/spec.md section 11

    def inference(self, grid, q, image, run, **options):
        return simulate_iverilog(image, run_start(grid, image, run), run, **options)

    def paths(self, grid, image, run, starts, **options):
        return paths_iverilog(image, run, starts, **options)

    def learn(self, grid, cfg, q_init=None, learner="classic", **options):
        if check_learner(learner, grid, cfg, self.name) == "pipelined":
            return learn_pipelined_iverilog(grid, cfg, q_init=q_init, lag=cfg.lag, **options)
        if cfg.algo == "double":                      # docs/spec.md 9.10
            return learn_double_iverilog(grid, cfg, q_init=q_init, **options)
        return learn_iverilog(grid, cfg, q_init=q_init, **options)

    def eight(self, grid, cfg, q_init=None, runs=AGENTS, **options):
        return learn_eight_iverilog(grid, cfg, q_init, runs=runs, **options)


@contextmanager
def _synth_dir(workdir, prefix):
    """Where a netlist the run needs is synthesised: ``workdir/synth``, or a temporary folder."""
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        yield Path(workdir) / "synth" if workdir else Path(tmp)


class GateBackend(Backend):
    """The synthesised OSU018 netlist with the cell models under Icarus. Both kinds take the flat
    netlist as ``netlist=``; without one the design is synthesised first (minutes), into
    ``workdir/synth`` or a temporary folder."""

    name = "gate"
    features = {**INFERENCE_FEATURES, "learn": LEARN_FEATURES}

    def inference(self, grid, q, image, run, netlist=None, liberty=None, **options):
        start = run_start(grid, image, run)
        if netlist is not None:
            return simulate_gate(image, start, run, netlist=netlist, **options)
        with _synth_dir(options.get("workdir"), "qaccel-gate-synth-") as where:
            return simulate_gate(image, start, run, netlist=gate_netlist(image, run, where, liberty=liberty),
                                 **options)

    def paths(self, grid, image, run, starts, netlist=None, liberty=None, **options):
        """The ``paths`` kind on the netlist (``netlist=``, else synthesised first); ``cells`` None
        (the netlist has no trace port)."""
        return paths_gate(image, run, starts, netlist=netlist, liberty=liberty, **options)

    def learn(self, grid, cfg, q_init=None, netlist=None, liberty=None, learner="classic", **options):
        """The classic learner's netlist (:func:`learn_gate`) or the pipelined one's
        (:func:`learn_pipelined_gate`, lag ``cfg.lag``, its single-port form with ``single_port=True``),
        ``netlist=`` or synthesised first for the run (``liberty``: the synthesis's)."""
        learner = check_learner(learner, grid, cfg, self.name)
        if learner == "pipelined":
            run = partial(learn_pipelined_gate, lag=cfg.lag)
            make = partial(pipelined_netlist, lag=cfg.lag, single_port=options.get("single_port", False))
        else:
            run, make = learn_gate, learner_netlist
        if netlist is not None:
            return run(grid, cfg, q_init=q_init, netlist=netlist, **options)
        with _synth_dir(options.get("workdir"), "qaccel-learn-gate-synth-") as where:
            return run(grid, cfg, q_init=q_init, netlist=make(grid, cfg, where, liberty=liberty), **options)
