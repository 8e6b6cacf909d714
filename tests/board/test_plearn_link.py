# amaranth: UnusedElaboratable=no
"""The pipelined learner through the board (docs/uart.md, "The learner bitstream"; docs/board.md): the
host driver talks over the simulated serial port to the pipelined learner behind the UART and the host
link; the records and the Q-table it reads back equal the fixed-point model's, exact and lagged
(docs/spec.md 9.8), and the policy words are the table's (9.3). What the bitstream cannot run is
refused by the driver before anything is sent, and by the gateware (LENGTH, VALUE, UNKNOWN) when a
host sends it anyway."""

import dataclasses
import json

import numpy as np
import pytest

from gateware.link.board import BoardDesign
from gateware.link.target import LEARN_CONFIG_FIELDS, PIPELINED_LEARN_CONFIG_FIELDS
from qaccel.board import Board
from qaccel.board.build import BOARDS, LearnerMemories, blocks, check_fits, learner_blocks
from qaccel.board.driver import LinkError
from qaccel.board.protocol import Command, learn_config_payload
from qaccel.board.sim_port import SimSerial
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig, policy_words
from qaccel.maps import load_map, random_map
from qaccel.pack import pack
from qaccel.rewards import PRESETS
from qaccel.tiles import Tile
from qaccel.runs.learning import first_learn_difference, learn_on

CLK, DIVISOR, TIMEOUT = 1_000_000, 4, 400


def plearner_board(grid, cfg, ratio=1.0, single_port=False):
    """The pipelined learner's board design, its accelerator clock ``ratio`` times the link's (its
    single-port form, the iCEBreaker's for a table in SPRAM, with ``single_port``)."""
    design = BoardDesign(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                         step_bits=cfg.step_bits, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT, learn=True,
                         learner="pipelined", core_hz=round(CLK * ratio), single_port=single_port)
    return Board(SimSerial(design), timeout=0.05)


@pytest.mark.parametrize("lag,slippery,n_actions,ratio", [(0, True, 4, 0.45), (3, False, 8, 1.7), (3, True, 4, 1.0)])
def test_pipelined_learning_on_the_board_equals_the_model(lag, slippery, n_actions, ratio):
    """A run from a non-zero table with negative rewards: every record, every Q entry, the policy words
    and the saturation flag equal the model's of the same lag (the learner's clock slower and faster than
    the link's). The lag is not lost on the way: the model's exact and lagged runs differ here."""
    grid = random_map(3, 4, np.random.default_rng(5))
    cfg = LearnConfig.make(12, 20, rewards=PRESETS["warehouse"], slippery=slippery, seed=99, n_actions=n_actions,
                           grid=grid, epsilon_decay=0.9, lag=lag)
    q_init = np.random.default_rng(3).integers(-300, 300, size=(grid.n_states, n_actions))
    board = plearner_board(grid, cfg, ratio)
    assert board.info().pipelined
    got = board.learn(grid, cfg, q_init, window=4)
    want, _ = learn_on("model", grid, cfg, q_init)
    assert first_learn_difference(got, want) is None
    assert got.records == want.records and (got.q == want.q).all()
    assert got.policy == policy_words(want.q, cfg.q_bits) == list(want.policy)
    assert got.status.done and got.status.records == cfg.episodes and got.cycles > 0
    other, _ = learn_on("model", grid, LearnConfig.make(12, 20, rewards=PRESETS["warehouse"], slippery=slippery,
                                                        seed=99, n_actions=n_actions, grid=grid,
                                                        epsilon_decay=0.9, lag=3 - lag), q_init)
    assert (other.q != want.q).any()


@pytest.mark.parametrize("lag", [0])       # lagged: tests/gateware/test_pipelined_single_port.py
def test_single_port_form_on_the_board_equals_the_model(lag):
    """The single-port form (docs/spec.md 9.9; the Q table as in SPRAM) behind the link: the host's
    table written through the one port, the run, the read-back -- all equal to the model's."""
    grid = random_map(3, 4, np.random.default_rng(7))
    cfg = LearnConfig.make(10, 20, rewards=PRESETS["warehouse"], slippery=True, seed=21, grid=grid,
                           epsilon_decay=0.9, lag=lag)
    q_init = np.random.default_rng(4).integers(-300, 300, size=(grid.n_states, 4))
    got = plearner_board(grid, cfg, 1.3, single_port=True).learn(grid, cfg, q_init, window=4)
    want, _ = learn_on("model", grid, cfg, q_init)
    assert first_learn_difference(got, want) is None and (got.q == want.q).all()
    assert got.policy == list(want.policy) and got.status.done


def test_the_bitstream_says_it_is_the_pipelined_learner_and_refuses_what_it_lacks():
    """INFO's W byte has bit 6 set (and W in bits 0..5); LEARN_CONFIG is 38 bytes (lagged, then the
    classic layout from episodes on): the classic 39 bytes are LENGTH, lagged 2 is VALUE; READ_POLICY
    is UNKNOWN (no policy memory); the driver refuses SARSA and a lag the bitstream lacks, naming them."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(2, 10, grid=grid)
    board = plearner_board(grid, cfg)
    info = board.info()
    assert info.learner and info.pipelined and info.q_bits == cfg.q_bits == 16
    payload = learn_config_payload(cfg, grid.start, pipelined=True)
    assert len(payload) == sum(n for _, n in PIPELINED_LEARN_CONFIG_FIELDS) == 38
    assert len(learn_config_payload(cfg, grid.start)) == sum(n for _, n in LEARN_CONFIG_FIELDS) == 39
    for cmd, data, code in ((Command.LEARN_CONFIG, learn_config_payload(cfg, grid.start), "LENGTH"),
                            (Command.LEARN_CONFIG, b"\x02" + payload[1:], "VALUE"),
                            (Command.READ_POLICY, b"\x00\x00", "UNKNOWN"),
                            (Command.READ_Q, (16).to_bytes(2, "little"), "VALUE")):
        with pytest.raises(LinkError, match=code):
            board.command(cmd, data)
    board.command(Command.LEARN_CONFIG, payload)             # the right layout is taken
    for bad, flag in ((dict(algo="sarsa"), "--algo sarsa"), (dict(lag=5), "--lag 5"),
                      (dict(starts="random"), "--starts random")):
        with pytest.raises(UserError, match=flag):
            board.learn(grid, LearnConfig.make(2, 10, grid=grid, **bad))


def test_the_classic_bitstream_refuses_a_lag_and_both_refuse_walls():
    """A lag on the classic bitstream, and a map with walls on either (2-bit environments): refused by the
    driver, naming the option, before anything is sent."""
    grid = load_map("thesis4x4")
    design = BoardDesign(4, 4, 4, 16, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT, learn=True)
    board = Board(SimSerial(design), timeout=0.05)
    assert board.info().learner and not board.info().pipelined
    with pytest.raises(UserError, match="--lag 3.*--learner pipelined"):
        board.learn(grid, LearnConfig.make(2, 10, grid=grid, lag=3))
    walls = load_map("indoor11x11")
    assert walls.has_walls
    for learner in ("classic", "pipelined"):
        design = BoardDesign(11, 11, 4, 16, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT, learn=True, learner=learner)
        with pytest.raises(UserError, match="--map indoor11x11: a map with walls"):
            Board(SimSerial(design), timeout=0.05).learn(walls, LearnConfig.make(2, 10, grid=walls))


def test_board_learn_command_with_the_pipelined_learner(capsys):
    """``qaccel board learn --port sim --learner pipelined --lag 3 --json`` equals the lagged model."""
    from qaccel.cli import main
    from qaccel.record import Record

    status = main(["board", "learn", "--port", "sim", "--learner", "pipelined", "--lag", "3", "--map", "thesis4x4",
                   "--episodes", "6", "--max-steps", "25", "--slippery", "--seed", "11", "--rewards", "warehouse",
                   "--json"])
    assert status == 0
    out = json.loads(capsys.readouterr().out)
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(6, 25, rewards=PRESETS["warehouse"], slippery=True, seed=11, grid=grid, lag=3)
    want, _ = learn_on("model", grid, cfg)
    assert [Record.from_dict(d) for d in out["episodes"]] == want.records
    assert out["q"] == want.q.tolist() and out["policy"] == list(want.policy)


@pytest.mark.parametrize("lag", [0, 3])
def test_a_map_with_walls_on_the_walls_form_equals_the_model(lag):
    """The walls form (BoardDesign walls=True: 3-bit tiles, r_wall at the end of a 42-byte LEARN_CONFIG,
    INFO bit 7): a random wall map with R_W != R_T learns as the model does, exact and lagged; the same
    map on the form without walls is refused by the driver, naming the map."""
    grid = random_map(4, 5, np.random.default_rng(8), 0.25, obstacle=Tile.W)
    assert grid.has_walls
    cfg = LearnConfig.make(15, 25, rewards=PRESETS["indoor"], seed=7, grid=grid, epsilon_decay=0.9, lag=lag)
    assert cfg.r_wall != cfg.r_step
    design = BoardDesign(grid.rows, grid.cols, 4, cfg.q_bits, episode_bits=cfg.episode_bits, step_bits=cfg.step_bits,
                         clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT, learn=True, learner="pipelined", walls=True)
    board = Board(SimSerial(design), timeout=0.05)
    info = board.info()
    assert info.pipelined and info.walls and info.q_bits == cfg.q_bits
    assert len(learn_config_payload(cfg, grid.start, pipelined=True, walls=True)) == 42
    got = board.learn(grid, cfg, window=4)
    want, _ = learn_on("model", grid, cfg)
    assert first_learn_difference(got, want) is None and (got.q == want.q).all()
    # blocked moves happen in this run and R_W reaches the learner: another R_W gives another table
    other, _ = learn_on("model", grid, dataclasses.replace(cfg, r_wall=cfg.r_wall - 3))
    assert (other.q != want.q).any()
    plain = BoardDesign(grid.rows, grid.cols, 4, cfg.q_bits, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT,
                        learn=True, learner="pipelined")
    with pytest.raises(UserError, match="a map with walls; this learner bitstream has the 2-bit"):
        Board(SimSerial(plain), timeout=0.05).learn(grid, cfg)


def test_board_learn_command_on_a_map_with_walls(tmp_path, capsys):
    """``qaccel board learn --port sim --learner pipelined`` on a text map with walls simulates the walls
    form and equals the model, R_W from --reward-wall."""
    from qaccel.cli import main
    from qaccel.maps import load_map as load

    path = tmp_path / "walls.txt"
    path.write_text("STWT\nTTWT\nTTTE\n")
    argv = ["board", "learn", "--port", "sim", "--learner", "pipelined", "--map", str(path), "--episodes", "8",
            "--max-steps", "20", "--rewards", "warehouse", "--reward-wall", "-3", "--seed", "5", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    grid = load(str(path))
    assert grid.has_walls
    cfg = LearnConfig.make(8, 20, rewards=dataclasses.replace(PRESETS["warehouse"], wall=-3), seed=5, grid=grid)
    want, _ = learn_on("model", grid, cfg)
    assert out["q"] == want.q.tolist() and out["policy"] == list(want.policy)


def test_block_ram_counts_by_hand():
    """The blocks of :func:`qaccel.board.build.blocks`: an iCE40 EBR is 256 x 16 (or 2048 x 2), an ECP5
    DP16KD 1024 x 18 (or 8192 x 2). 4x4 and 8x8 on the iCE40: 4 + 1 (tests/board/test_pipelined_bram.py
    sees Yosys map 8x8 so); 32x32: 4 x 4 + 1 = 17; 64x64: 4 x 16 + 2 = 66, more than the UP5K's 30;
    ECP5 32x32: 4 + 1; 128x128: 4 x 16 + 2 = 66, more than the 25F's 56, fewer than the 45F's 108.
    Beyond the UP5K's EBR the Q table goes to its 4 SPRAMs of 16,384 x 16 (the single-port form): a row
    of 4 x 16 bits is 4 SPRAMs side by side up to 16,384 rows (64x64, 128x128; the environment 2 and 8
    EBR of 2048 x 2), and 256x256 (65,536 rows: 4 x 256 + 32 = 1056 EBR) would need 16."""
    assert blocks("ice40", 16, 64) == 4 and blocks("ice40", 16, 2) == 1
    assert blocks("ice40", 1024, 64) == 16 and blocks("ice40", 4096, 2) == 2
    assert blocks("ecp5", 1024, 64) == 4 and blocks("ecp5", 16384, 64) == 64 and blocks("ecp5", 16384, 2) == 2

    def image(n):
        grid = load_map("thesis4x4") if n == 4 else random_map(n, n, np.random.default_rng(1), 0.1)
        return pack(grid, np.zeros((grid.n_states, 4)), 14)

    assert learner_blocks("ice40", image(4), 16) == 5 and learner_blocks("ice40", image(32), 16) == 17
    ice = BOARDS["icebreaker"]
    assert check_fits(ice, "icebreaker", image(32)) == LearnerMemories(17, 0, False)
    assert check_fits(ice, "icebreaker", image(64)) == LearnerMemories(2, 4, True)
    big = image(128)
    assert check_fits(ice, "icebreaker", big) == LearnerMemories(8, 4, True)
    with pytest.raises(UserError, match="256x256 map.*1056 block RAMs.*icebreaker's FPGA has 30; in SPRAM the Q "
                                        "table needs 16, the FPGA has 4"):
        check_fits(ice, "icebreaker", image(256))
    with pytest.raises(UserError, match="66 block RAMs.*has 56 \\(docs"):
        check_fits(BOARDS["ulx3s-25f"], "ulx3s-25f", big)
    assert check_fits(BOARDS["ulx3s-45f"], "ulx3s-45f", big) == LearnerMemories(66, 0, False)


@pytest.mark.parametrize("argv,flag", [
    (["--learner", "pipelined", "--board", "icebreaker"], "--learner pipelined: a learner is built with --learn"),
    (["--learn", "--learner", "pipelined", "--board", "icebreaker", "--map", "{big}"], "256x256 map"),
    (["--learn", "--learner", "pipelined", "--board", "icebreaker", "--actions", "8"], "--actions 8: the pipelined "
     "learner with 8 actions does not fit the icebreaker's FPGA"),
    (["--learn", "--learner", "classic", "--board", "ulx3s-25f", "--map", "indoor11x11"], "--map indoor11x11 has "
     "walls: the classic "
     "learner's board bitstream has no walls form"),
    (["--board", "icebreaker", "--map", "indoor11x11"], "the inference top's board bitstream has no walls form"),
    (["--learn", "--learner", "classic", "--board", "icebreaker"], "the classic learner does not fit the icebreaker's FPGA with the host "
     "link (its Q memory and update lanes need more logic cells than it has, docs/board.md); give --learner "
     "pipelined"),
])
def test_board_build_refusals_exit_2(argv, flag, tmp_path, capsys):
    """Refused before any tool runs: --learner without --learn, a map too large for the board's block RAM."""
    from qaccel.cli import main

    big = tmp_path / "big.txt"
    rows = ["S" + "F" * 255] + ["F" * 256] * 254 + ["F" * 255 + "G"]
    big.write_text("\n".join(rows) + "\n")
    argv = [a.replace("{big}", str(big)) for a in argv]
    if "--map" not in argv:
        argv += ["--map", "thesis4x4"]
    status = main(["board", "build", *argv, "-o", str(tmp_path / "out")])
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
