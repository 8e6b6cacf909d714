"""Which single learner a hardware learning run uses (``--learner``, docs/spec.md sections 9.6 and 9.9),
and what each one runs: :func:`check_learner` refuses, before anything is built, a run the chosen
learner cannot do (exit 2, naming the option)."""

from gateware.learn.pipelined import LAGS, STAGES

from qaccel.errors import UserError

#: ``--learner``: the classic learner (:class:`gateware.learn.learner.QLearner`, 9.6, the default) and
#: the pipelined one (:class:`gateware.learn.pipelined.PipelinedLearner`, 9.9).
LEARNERS = ("classic", "pipelined")

#: The pipelined learner's board bitstreams as ``check_learner`` names them: built for a map without walls,
#: and its walls form (docs/board.md).
BOARD, BOARD_WALLS = "board", "board (walls form)"

#: Where the pipelined learner has no walls form (docs/spec.md 11.1): its board bitstream built for a map
#: without walls.
NO_WALLS_BACKENDS = (BOARD,)

#: Where the pipelined learner has no random ties (docs/spec.md 11.3): its board bitstreams (either
#: form; they are built without the option).
NO_RANDOM_TIES_BACKENDS = (BOARD, BOARD_WALLS)

#: Where the pipelined learner has no exploring starts (docs/spec.md 11.2): its board bitstreams (either
#: form; they are built without the option).
NO_RANDOM_STARTS_BACKENDS = (BOARD, BOARD_WALLS)

#: The lags each learner runs on hardware (docs/spec.md 9.8); the model computes every D.
LEARNER_LAGS = {"classic": (0,), "pipelined": LAGS}


def check_learner(learner, grid, cfg, backend):
    """``learner`` when the run ``cfg`` on ``grid`` is one it runs on ``backend`` (a name); else a
    :class:`~qaccel.errors.UserError` naming the option it lacks."""
    if learner not in LEARNERS:
        raise UserError(f"--learner {learner}: expected one of {', '.join(LEARNERS)}")
    lags = LEARNER_LAGS[learner]
    if cfg.lag not in lags:
        raise UserError(f"--lag {cfg.lag}: the {learner} learner on --backend {backend} runs --lag "
                        f"{' or '.join(map(str, lags))} (docs/spec.md 9.8; the model runs every D)"
                        + (f"; --learner pipelined runs --lag {' or '.join(map(str, STAGES))}"
                           if learner == "classic" else ""))
    if cfg.algo == "double":
        return check_double(learner, grid, cfg, backend)
    if learner == "classic":
        return learner
    board = backend in (BOARD, BOARD_WALLS)
    lacks = [(cfg.algo not in ("q", "sarsa"), f"--algo {cfg.algo}: the pipelined learner runs Q-learning and SARSA "
              f"(docs/spec.md 9.9); use --learner classic"),
             (cfg.algo == "sarsa" and board, f"--algo sarsa: this pipelined learner's {backend} bitstream runs "
              f"Q-learning (built without SARSA, docs/spec.md 9.9); --backend amaranth, iverilog or verilator runs it"),
             (cfg.ecc != "none", f"--ecc {cfg.ecc}: the pipelined learner has no memory code (docs/spec.md 9.9); "
              f"use --learner classic")]
    for missing, message in lacks:
        if missing:
            raise UserError(message)
    if backend in NO_RANDOM_STARTS_BACKENDS and cfg.starts != "fixed":
        raise UserError(f"--starts {cfg.starts}: the pipelined learner's {backend} design starts every episode at "
                        f"the map's start (its bitstream is built without exploring starts, docs/spec.md 9.9); "
                        f"--backend amaranth, iverilog or verilator runs it")
    if backend in NO_RANDOM_TIES_BACKENDS and cfg.ties != "lowest":
        raise UserError(f"--ties {cfg.ties}: the pipelined learner's {backend} design breaks ties by the lowest code "
                        f"(its bitstream is built without random ties, docs/spec.md 9.9); use --learner classic")
    if backend in NO_WALLS_BACKENDS:
        walls = [(grid.has_walls, f"a map with walls (--map {grid.name})"),
                 (cfg.r_wall != cfg.r_step, "--reward-wall other than the step reward")]
        for missing, option in walls:
            if missing:
                raise UserError(f"{option}: this pipelined learner's {backend} bitstream has no walls form (it was "
                                f"built for a map without walls); build it with the map (docs/board.md)")
    return learner


#: The hardware backends that run ``--algo double`` (:class:`gateware.learn.double.DoubleQLearner`).
DOUBLE_BACKENDS = ("amaranth", "iverilog", "verilator")


def check_double(learner, grid, cfg, backend):
    """``learner`` when the double Q-learning run ``cfg`` on ``grid`` is one the double learner runs on
    ``backend`` (docs/spec.md 9.10); else a :class:`~qaccel.errors.UserError` naming the option."""
    if learner != "classic":
        raise UserError(f"--learner {learner} with --algo double: the pipelined learner runs Q-learning only "
                        f"(docs/spec.md 9.9); --algo double has its own learner (9.10): give --learner classic")
    if backend not in DOUBLE_BACKENDS:
        raise UserError(f"--algo double on --backend {backend}: the double learner runs on "
                        f"{', '.join(DOUBLE_BACKENDS)} and the model (docs/spec.md 9.10); the gate backend "
                        f"simulates the classic learner's netlist only")
    if cfg.starts != "fixed":
        raise UserError(f"--starts {cfg.starts} with --algo double: the double learner starts every episode at the "
                        f"map's start (docs/spec.md 9.10); the model (--backend model) runs exploring starts")
    if cfg.ecc != "none":
        raise UserError(f"--ecc {cfg.ecc} with --algo double: the double learner's memories have no code "
                        f"(docs/spec.md 9.10)")
    return learner
