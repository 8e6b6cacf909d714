"""The ``verilator`` backend: the generated Verilog compiled by Verilator (once per design, cached)."""

from gateware.learn.eight import AGENTS
from qaccel.backends.base import Backend
from qaccel.backends.amaranth.eight import EIGHT_FEATURES
from qaccel.backends.tops import INFERENCE_FEATURES, run_start
from qaccel.backends.verilator.eight import learn_eight_verilator
from qaccel.backends.verilator.faults import runs_verilator
from qaccel.backends.verilator.inference import simulate_verilator
from qaccel.backends.verilator.learner import learn_verilator
from qaccel.backends.learners import check_learner
from qaccel.backends.verilator.double import learn_double_verilator
from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
from qaccel.backends.amaranth.learner import LEARN_FEATURES
from qaccel.backends.verilator.paths import paths_verilator
from qaccel.errors import UserError
from qaccel.maps.grid import MAX_SIDE, THESIS_MAX_SIDE

#: The kinds whose designs hold maps up to :attr:`VerilatorBackend.max_side` (the eight learners, with
#: their 32x32 limit, hold :data:`~qaccel.maps.grid.THESIS_MAX_SIDE`; docs/spec.md section 11.6).
LARGE_MAP_KINDS = ("inference", "paths", "learn")   # learn: built and run on 128x128 and 256x256 wall maps


class VerilatorBackend(Backend):
    """Verilator-compiled designs (:mod:`qaccel.backends.base` for the kinds)."""

    name = "verilator"
    max_side = MAX_SIDE
    features = {**INFERENCE_FEATURES, "learn": LEARN_FEATURES, "eight": EIGHT_FEATURES}  # docs/spec.md section 11

    def check(self, kind, grid, *args, **asked):
        """:meth:`Backend.check`, with the limit of docs/spec.md section 11.6 by kind: 256 x 256 for
        :data:`LARGE_MAP_KINDS`, 32 x 32 for the learners' kinds."""
        side = self.max_side if kind in LARGE_MAP_KINDS else THESIS_MAX_SIDE
        if grid.rows > side or grid.cols > side:
            raise UserError(f"--map {grid.name}: the map is {grid.rows}x{grid.cols}; the {self.name} backend's "
                            f"{kind} runs hold at most {side}x{side} (docs/spec.md section 11.6)")
        super().check(kind, grid, *args, **asked)

    def inference(self, grid, q, image, run, **options):
        """:func:`~qaccel.backends.verilator.inference.simulate_verilator`; a map over 32 x 32 is loaded
        through the write ports (``load=True``) unless ``load`` is given: the memories' inline
        contents would take Verilator minutes to compile (a 256 x 256 map: 6 min; its design without
        contents: 35 s, and one build serves every table of the geometry)."""
        if max(grid.rows, grid.cols) > THESIS_MAX_SIDE:
            options.setdefault("load", True)
        return simulate_verilator(image, run_start(grid, image, run), run, **options)

    def paths(self, grid, image, run, starts, **options):
        return paths_verilator(image, run, starts, **options)

    def learn(self, grid, cfg, q_init=None, learner="classic", **options):
        """The classic learner (:func:`learn_verilator`) or the pipelined one; the pipelined learner of a map
        over 32 x 32 is loaded through the write ports (``load=True``) unless ``load`` is given."""
        if check_learner(learner, grid, cfg, self.name) == "pipelined":
            if max(grid.rows, grid.cols) > THESIS_MAX_SIDE:
                options.setdefault("load", True)
            return learn_pipelined_verilator(grid, cfg, q_init=q_init, lag=cfg.lag, **options)
        if cfg.algo == "double":                      # docs/spec.md 9.10
            return learn_double_verilator(grid, cfg, q_init=q_init, **options)
        return learn_verilator(grid, cfg, q_init=q_init, **options)

    def eight(self, grid, cfg, q_init=None, runs=AGENTS, **options):
        return learn_eight_verilator(grid, cfg, q_init, runs=runs, **options)

    def faults(self, image, start, run, upsets, workdir=None, cache=None, **options):
        outputs, _seconds = runs_verilator(image, start, run, upsets, workdir, cache)
        return outputs
