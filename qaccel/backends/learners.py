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


#: How a bitstream is built with the options (docs/board.md).
BOARD_BUILD = "qaccel board build --learn --learner pipelined"


def check_board_options(backend, cfg, bitstream=None):
    """Refuse (exit 2, naming the flag and the build) a run ``cfg`` the board bitstream ``backend`` (its name)
    was not built for, by the build options ``bitstream`` reports (its INFO reply, docs/uart.md:
    ``random_ties``, docs/spec.md 11.3, and ``random_starts``, 11.2; None, or an INFO without them: built
    without): ``--starts random`` without exploring starts, ``--ties random`` without random ties, and
    ``--ties lowest`` with them (a build parameter, no run-time input)."""
    ties, starts = getattr(bitstream, "random_ties", False), getattr(bitstream, "random_starts", False)
    if cfg.starts != "fixed" and not starts:
        raise UserError(f"--starts {cfg.starts}: this pipelined learner's {backend} bitstream was built without "
                        f"exploring starts (every episode from the map's start, docs/spec.md 11.2): build it with "
                        f"{BOARD_BUILD} --starts random (docs/board.md); --backend amaranth, iverilog or verilator "
                        f"runs it")
    if (cfg.ties == "random") != ties:
        raise UserError(f"--ties {cfg.ties}: this pipelined learner's {backend} bitstream was built "
                        + (f"without random ties (the lowest code, docs/spec.md 11.3): build it with {BOARD_BUILD} "
                           "--ties random (docs/board.md)" if not ties else
                           "with random ties (a build option, docs/spec.md 11.3): give --ties random, or build it "
                           "without (docs/board.md)"))

#: The lags each learner runs on hardware (docs/spec.md 9.8); the model computes every D.
LEARNER_LAGS = {"classic": (0,), "pipelined": LAGS}


def check_learner(learner, grid, cfg, backend, bitstream=None):
    """``learner`` when the run ``cfg`` on ``grid`` is one it runs on ``backend`` (a name; on a board,
    :data:`BOARD` or :data:`BOARD_WALLS` with ``bitstream`` its INFO reply, :func:`check_board_options`);
    else a :class:`~qaccel.errors.UserError` naming the option it lacks."""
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
    if board:
        check_board_options(backend, cfg, bitstream)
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
                        f"simulates the classic and pipelined learners' netlists, not the double learner's")
    if cfg.starts != "fixed":
        raise UserError(f"--starts {cfg.starts} with --algo double: the double learner starts every episode at the "
                        f"map's start (docs/spec.md 9.10); the model (--backend model) runs exploring starts")
    if cfg.ecc != "none":
        raise UserError(f"--ecc {cfg.ecc} with --algo double: the double learner's memories have no code "
                        f"(docs/spec.md 9.10)")
    return learner


def choose_learner(grid, cfg, backend):
    """The single learner a hardware run uses when ``--learner`` is not given (docs/spec.md 9.9): the
    pipelined one when it runs ``cfg`` on ``grid`` on ``backend`` (:func:`check_learner`), else the classic
    one (a memory code, ``--algo double``); a run neither runs raises the pipelined learner's
    :class:`~qaccel.errors.UserError` (the classic one's for ``--algo double``, its own form)."""
    if cfg.algo == "double":
        return check_learner("classic", grid, cfg, backend)
    try:
        return check_learner("pipelined", grid, cfg, backend)
    except UserError as why:
        try:
            return check_learner("classic", grid, cfg, backend)
        except UserError:
            raise why from None
