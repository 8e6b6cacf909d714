# amaranth: UnusedElaboratable=no
"""On-chip learning through the board (docs/uart.md, "The learner bitstream"): the host driver
talks over the simulated serial port to the learner behind the UART and the host link; the
records, the Q-table and the policy memory it reads back equal the fixed-point model's."""

import json

import numpy as np
import pytest

from gateware.link.board import BoardDesign
from qaccel.board import Board
from qaccel.board.driver import BoardMismatch, LinkError
from qaccel.board.protocol import Command, Error, encode
from qaccel.board.sim_port import SimSerial
from qaccel.learnconfig import LearnConfig
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map, random_map
from qaccel.rewards import PRESETS
from sw.learn import learn

CLK, DIVISOR, TIMEOUT = 1_000_000, 4, 400


def learner_board(grid, cfg, ratio=1.0):
    """The learner board design, its accelerator clock ``ratio`` times the link's."""
    design = BoardDesign(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                         step_bits=cfg.step_bits, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT, learn=True,
                         core_hz=round(CLK * ratio))
    return Board(SimSerial(design), timeout=0.05)


@pytest.mark.parametrize("algo,slippery,n_actions,ratio", [("q", True, 4, 0.45), ("sarsa", False, 8, 1.7)])
def test_learning_on_the_board_equals_the_model(algo, slippery, n_actions, ratio):
    """A small run from a non-zero table with negative rewards (two's complement on the wire):
    every record, every Q entry, every policy word and the saturation flag equal the model's
    (the learner's clock slower than the link's, and faster: WRITE_Q rows and READ_Q words cross)."""
    grid = random_map(3, 4, np.random.default_rng(5))
    cfg = LearnConfig.make(12, 20, algo=algo, rewards=PRESETS["warehouse"], slippery=slippery, seed=99,
                           n_actions=n_actions, grid=grid, epsilon_decay=0.9)
    rng = np.random.default_rng(3)
    q_init = rng.integers(-300, 300, size=(grid.n_states, n_actions))
    board = learner_board(grid, cfg, ratio)
    got = board.learn(grid, cfg, q_init, window=4)
    want = learn(grid, cfg, q_init=q_init)
    assert first_learn_difference(got, want) is None
    assert got.records == want.records and (got.q == want.q).all() and got.policy == want.policy
    assert got.status.done and got.status.records == cfg.episodes and got.cycles > 0
    # a second run continues from the table the board holds: start again from q_init and it repeats
    again = board.learn(grid, cfg, q_init, window=4)
    assert first_learn_difference(again, want) is None


def test_learner_commands_are_refused_where_they_do_not_belong():
    """The inference commands on the learner, the learner's on an inference top: UNKNOWN; a read
    past the memory: VALUE; an inference run on the learner bitstream: refused by the driver."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(2, 10, grid=grid)
    board = learner_board(grid, cfg)
    info = board.info()
    assert info.learner and info.q_bits == cfg.q_bits
    for cmd, payload, code in ((Command.CONFIG, bytes(17), "UNKNOWN"), (Command.WRITE_POLICY, bytes(4), "UNKNOWN"),
                               (Command.READ_Q, (16).to_bytes(2, "little"), "VALUE"),
                               (Command.START, b"\x01\x00", "STATE")):
        with pytest.raises(LinkError, match=code):
            board.command(cmd, payload)
    assert Error.UNKNOWN.name == "UNKNOWN"
    inference = Board(SimSerial(BoardDesign(4, 4, 4, 14, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT)), timeout=0.05)
    with pytest.raises(LinkError, match="UNKNOWN"):
        inference.command(Command.READ_Q, b"\x00\x00")
    with pytest.raises(BoardMismatch, match="--learn"):
        inference.learn(grid, cfg)
    port = inference.port
    port.write(encode(Command.STATUS))                  # and it still answers
    assert inference._reply().type == 0x80 | Command.STATUS


def test_board_learn_command_on_the_simulated_board(capsys):
    """``qaccel board learn --port sim --json``: the command, the driver and the learner board
    design; its JSON equals the model's run (records, table, policy)."""
    from qaccel.cli import main
    from qaccel.record import Record

    status = main(["board", "learn", "--port", "sim", "--map", "thesis4x4", "--episodes", "6", "--max-steps", "25",
                   "--slippery", "--seed", "11", "--rewards", "warehouse", "--json"])
    assert status == 0
    out = json.loads(capsys.readouterr().out)
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(6, 25, rewards=PRESETS["warehouse"], slippery=True, seed=11, grid=grid)
    want = learn(grid, cfg)
    assert [Record.from_dict(d) for d in out["episodes"]] == want.records and out["backend"] == "board"
    assert out["q"] == want.q.tolist() and out["policy"] == list(want.policy)


@pytest.mark.parametrize("argv,flag", [
    (["--episodes", "0"], "--episodes"),
    (["--episodes", "3", "--q-bits", "1"], "--q-bits"),
    (["--episodes", "3", "--window", "1"], "--window"),
    (["--episodes", "3", "--rows", "-1"], "--rows -1"),
    (["--episodes", "3", "--timeout", "0"], "--timeout 0"),
    (["--episodes", "3", "--alpha", "2"], "--alpha"),
    (["--episodes", "3", "--qtable-init", "no-such.npy"], "no-such.npy"),
])
def test_board_learn_bad_input_exits_2_naming_it(argv, flag, capsys):
    from qaccel.cli import main

    status = main(["board", "learn", "--port", "sim", "--map", "thesis4x4", *argv])
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
