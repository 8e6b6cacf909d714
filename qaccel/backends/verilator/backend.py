"""The ``verilator`` backend: the generated Verilog compiled by Verilator (once per design, cached)."""

from gateware.learn.eight import AGENTS
from qaccel.backends.base import Backend
from qaccel.backends.verilator.eight import learn_eight_verilator
from qaccel.backends.verilator.faults import runs_verilator
from qaccel.backends.verilator.inference import simulate_verilator
from qaccel.backends.verilator.learner import learn_verilator


class VerilatorBackend(Backend):
    """Verilator-compiled designs (:mod:`qaccel.backends.base` for the kinds)."""

    name = "verilator"

    def inference(self, grid, q, image, run, **options):
        return simulate_verilator(image, grid.start, run, **options)

    def learn(self, grid, cfg, q_init=None, **options):
        return learn_verilator(grid, cfg, q_init=q_init, **options)

    def eight(self, grid, cfg, q_init=None, runs=AGENTS, **options):
        return learn_eight_verilator(grid, cfg, q_init, runs=runs, **options)

    def faults(self, image, start, run, upsets, workdir=None, cache=None, **options):
        outputs, _seconds = runs_verilator(image, start, run, upsets, workdir, cache)
        return outputs
