"""The ``amaranth`` backend: the gateware itself in ``amaranth.sim``, every kind of run."""

from gateware.learn.eight import AGENTS
from qaccel.backends.amaranth.eight import learn_eight_amaranth
from qaccel.backends.amaranth.faults import runs_amaranth
from qaccel.backends.amaranth.inference import simulate_amaranth
from qaccel.backends.amaranth.learner import LEARN_FEATURES, learn_amaranth
from qaccel.backends.amaranth.paths import paths_amaranth
from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
from qaccel.backends.learners import check_learner
from qaccel.backends.amaranth.double import learn_double_amaranth
from qaccel.backends.tops import INFERENCE_FEATURES, run_start
from qaccel.backends.base import Backend
from qaccel.backends.amaranth.eight import EIGHT_FEATURES


class AmaranthBackend(Backend):
    """The Amaranth designs simulated by ``amaranth.sim`` (:mod:`qaccel.backends.base` for the kinds)."""

    name = "amaranth"
    features = {**INFERENCE_FEATURES, "learn": LEARN_FEATURES, "eight": EIGHT_FEATURES}  # docs/spec.md section 11

    def inference(self, grid, q, image, run, **options):
        return simulate_amaranth(image, run_start(grid, image, run), run, **options)

    def paths(self, grid, image, run, starts, **options):
        return paths_amaranth(image, run, starts, **options)

    def learn(self, grid, cfg, q_init=None, learner="classic", **options):
        if check_learner(learner, grid, cfg, self.name) == "pipelined":
            return learn_pipelined_amaranth(grid, cfg, q_init=q_init, lag=cfg.lag, **options)
        if cfg.algo == "double":                      # docs/spec.md 9.10
            return learn_double_amaranth(grid, cfg, q_init=q_init, **options)
        return learn_amaranth(grid, cfg, q_init=q_init, **options)

    def eight(self, grid, cfg, q_init=None, runs=AGENTS, **options):
        return learn_eight_amaranth(grid, cfg, q_init, runs=runs, **options)

    def faults(self, image, start, run, upsets, **options):
        return runs_amaranth(image, start, run, upsets)
