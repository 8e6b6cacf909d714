"""One simulator backend interface, in the spirit of cocotb's ``Runner``: one subclass of
:class:`Backend` per simulator, the kind of run a parameter.

The kinds of run (:data:`KINDS`; docs/spec.md sections 8, 9, 9.7, 10.4), each a method of the same
name with one signature for every simulator:

``inference(grid, q, image, run, **options) -> (records, cycles)``
    The greedy policy of the table ``q`` on the map ``grid``, packed as ``image``
    (:class:`qaccel.pack.Image`), from ``grid.start``, on an inference top (``run``, a
    :class:`qaccel.runconfig.RunConfig`, picks the top, the counters and the code).
``learn(grid, cfg, q_init=None, **options) -> (LearnResult, cycles)``
    One on-chip learning run (``cfg``, a :class:`qaccel.learnconfig.LearnConfig`) on the learner.
``eight(grid, cfg, q_init=None, runs=8, settings=None, **options) -> (list of LearnResult, cycles)``
    A job of ``runs`` runs on the eight-learner top, one result per run in run order; ``settings``
    a LearnConfig per run (per-run settings, docs/spec.md 9.7; ``cfg`` is then ignored).
``faults(image, start, run, upsets, **options) -> list of (records, status)``
    The runs of a fault campaign, one per :class:`Upset`.
``paths(grid, image, run, starts, **options) -> list of (record, cells)``
    The greedy path from every cell of ``starts`` (docs/spec.md section 11.4) in one simulation (one
    build): per start one run of one episode (``run.episodes`` 1, ``run.max_steps`` the step limit,
    epsilon 0, no slip) through the start inputs; ``record`` its section 5 record and ``cells`` the
    cells landed on, step by step (None where the backend cannot trace them).

``cycles`` counts clock cycles from start to done (None for the model). A backend serves a kind
when its class defines that method; :meth:`Backend.serves` says so. The registry of every backend
is :data:`qaccel.backends.BACKENDS`; the kind-level code that checks a backend against the model
is in :mod:`qaccel.runs`.

To add a simulator: subclass :class:`Backend`, implement the kinds it can run, and add an instance
to :data:`qaccel.backends.BACKENDS`. To add a kind of run: add its name here, a method on the
backends that can run it, and a module in :mod:`qaccel.runs` (docs/architecture.md).
"""

from dataclasses import dataclass

from qaccel.errors import UserError
from qaccel.maps.grid import THESIS_MAX_SIDE

#: What a run may ask beyond sections 4-10 (docs/spec.md section 11), by the name a backend lists in
#: :attr:`Backend.features`: a map with walls, exploring starts, ties broken by the PRNG, a wall
#: reward other than the step reward, and the ``paths`` of section 11.4 traced step by step.
FEATURES = {"walls": "a map with walls (W)", "random_starts": "--starts random",
            "random_ties": "--ties random", "wall_reward": "--reward-wall other than the step reward"}

#: The kinds of run, in the order ``qaccel`` documents them.
KINDS = ("inference", "learn", "eight", "faults", "paths")

#: The memories of the inference tops a fault campaign can hit: name -> submodule (docs/spec.md 10.4).
MEMORIES = {"env": "env_sram", "policy": "action_sram"}


@dataclass(frozen=True)
class Upset:
    """One run of a campaign: its PRNG ``seed`` and, unless it is a control run (``memory`` None),
    the stored word ``address`` of ``memory`` XORed with ``flips`` at the start of ``cycle``."""

    seed: int
    cycle: int = 0
    memory: str = None
    address: int = 0
    flips: int = 0


def zero_status():
    """The ``ecc_*`` outputs of a run without a memory code."""
    return {"corrected": 0, "detected": 0, "error": 0}


class Backend:
    """A simulator that runs some :data:`KINDS` of run; subclasses set :attr:`name` and define a
    method per kind they serve (the module docstring gives the signatures)."""

    #: The ``--backend`` name.
    name = None
    #: The largest side of a map this backend's designs hold (docs/spec.md section 11.6).
    max_side = THESIS_MAX_SIDE
    #: kind -> the :data:`FEATURES` this backend's runs of that kind support.
    features = {}

    def check(self, kind, grid, starts="fixed", ties="lowest", wall_reward=False):
        """:class:`~qaccel.errors.UserError` (exit 2) when a ``kind`` run on ``grid`` asks for what
        this backend cannot do (docs/spec.md sections 11.1 and 11.6): a map larger than
        :attr:`max_side`, or a feature (walls, exploring starts, random ties, a wall reward) its runs of
        ``kind`` lack. Called before anything runs."""
        if grid.rows > self.max_side or grid.cols > self.max_side:
            raise UserError(f"--map {grid.name}: the map is {grid.rows}x{grid.cols}; the {self.name} backend "
                            f"holds at most {self.max_side}x{self.max_side} (docs/spec.md section 11.6)")
        asked = [f for f, on in (("walls", grid.has_walls), ("random_starts", starts == "random"),
                                 ("random_ties", ties == "random"), ("wall_reward", wall_reward)) if on]
        have = self.features.get(kind, frozenset())
        for feature in asked:
            if feature not in have:
                raise UserError(f"--backend {self.name}: its {kind} runs do not support {FEATURES[feature]} "
                                f"yet (docs/spec.md section 11); use --backend model"
                                + (" or one that does" if kind != "faults" else ""))

    def serves(self, kind):
        """Whether this backend can run ``kind`` (one of :data:`KINDS`)."""
        if kind not in KINDS:
            raise ValueError(f"unknown kind of run {kind!r}; expected one of {', '.join(KINDS)}")
        return callable(getattr(self, kind, None))

    def run(self, kind, *args, **options):
        """Run ``kind`` with its arguments (the method of the same name)."""
        if not self.serves(kind):
            raise ValueError(f"backend {self.name} does not run {kind}")
        return getattr(self, kind)(*args, **options)

    def __repr__(self):
        return f"<{type(self).__name__} {self.name}: {', '.join(k for k in KINDS if self.serves(k))}>"
