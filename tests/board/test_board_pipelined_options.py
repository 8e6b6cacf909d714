# amaranth: UnusedElaboratable=no
"""The pipelined learner's bitstream built with random ties and exploring starts (``qaccel board build
--learn --learner pipelined --ties random --starts random``; docs/board.md, docs/uart.md): INFO's agents
byte says which options it has, LEARN_CONFIG then ends with ``random_starts`` and carries the fallback
cell; through the simulated UART the records and the table equal the fixed-point model's with each
option and both (a wall map with exploring starts too); a bitstream built without an option refuses
the run asking for it (exit 2, naming the flag and the build); and one real iCEBreaker build with both
options fits and meets its clock."""

import dataclasses
import json

import numpy as np
import pytest

from gateware.link.board import BoardDesign
from qaccel.backends.amaranth.learner import start_cell
from qaccel.board import Board
from qaccel.board.build import BOARDS, check_options, clock_plan
from qaccel.board.pll import ClockDivider
from qaccel.board.driver import LinkError
from qaccel.board.protocol import Command, Info, learn_config_payload
from qaccel.board.sim_port import SimSerial
from qaccel.cli import main
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, random_map
from qaccel.record import Record
from qaccel.rewards import PRESETS
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.tiles import Tile

CLK, DIVISOR, TIMEOUT = 1_000_000, 4, 400
#: The build command the refusals name (docs/board.md).
BUILD = "qaccel board build --learn --learner pipelined"


def options_board(grid, cfg, ties=False, starts=False, walls=False):
    """The pipelined learner's board design for ``grid`` built with random ties / exploring starts / walls."""
    design = BoardDesign(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                         step_bits=cfg.step_bits, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT, learn=True,
                         learner="pipelined", walls=walls, random_ties=ties, random_starts=starts)
    return Board(SimSerial(design), timeout=0.05)


def assert_equals_model(got, grid, cfg, q_init=None):
    """``got`` (a BoardLearn) equals the model's run of ``cfg``: records, table, policy, saturation."""
    want, _ = learn_on("model", grid, cfg, q_init)
    assert first_learn_difference(got, want) is None, first_learn_difference(got, want)
    assert got.records == want.records and (got.q == want.q).all() and got.policy == list(want.policy)
    assert got.status.done and got.status.records == cfg.episodes
    return want


@pytest.mark.parametrize("ties,starts,lag", [("random", "fixed", 0), ("lowest", "random", 3), ("random", "random", 0),
                                             ("random", "random", 3)])
def test_options_on_the_board_equal_the_model(ties, starts, lag):
    """Each option and both, exact and lagged: the board's run equals the model's, and the option reaches
    the learner (the model without it learns another table or other records)."""
    grid = random_map(3, 4, np.random.default_rng(5))
    cfg = LearnConfig.make(12, 20, rewards=PRESETS["warehouse"], slippery=True, seed=31, grid=grid,
                           epsilon_decay=0.8, lag=lag, ties=ties, starts=starts)
    board = options_board(grid, cfg, ties == "random", starts == "random")
    want = assert_equals_model(board.learn(grid, cfg, window=4), grid, cfg)
    plain, _ = learn_on("model", grid, dataclasses.replace(cfg, ties="lowest", starts="fixed"))
    assert plain.records != want.records or (plain.q != want.q).any()


def test_a_bitstream_with_exploring_starts_runs_fixed_starts_too():
    """``random_starts`` is a run-time input: the bitstream built with exploring starts runs ``--starts
    fixed`` (``random_starts`` 0, the map's start) equal to the model, from a non-zero table."""
    grid = random_map(3, 4, np.random.default_rng(2))
    cfg = LearnConfig.make(10, 20, rewards=PRESETS["warehouse"], seed=8, grid=grid, epsilon_decay=0.9)
    q_init = np.random.default_rng(4).integers(-300, 300, size=(grid.n_states, 4))
    assert_equals_model(options_board(grid, cfg, starts=True).learn(grid, cfg, q_init, window=4), grid, cfg, q_init)


@pytest.mark.parametrize("lag", [0, 3])
def test_a_wall_map_with_exploring_starts_equals_the_model(lag):
    """The walls form with exploring starts and random ties (LEARN_CONFIG: r_wall, then random_starts): a
    random wall map with R_W != R_T, whose episodes start from drawn free cells, equals the model."""
    grid = random_map(4, 5, np.random.default_rng(8), 0.25, obstacle=Tile.W)
    assert grid.has_walls
    cfg = LearnConfig.make(15, 25, rewards=PRESETS["indoor"], seed=7, grid=grid, epsilon_decay=0.9, lag=lag,
                           starts="random", ties="random")
    assert cfg.r_wall != cfg.r_step
    board = options_board(grid, cfg, ties=True, starts=True, walls=True)
    info = board.info()
    assert info.walls and info.random_ties and info.random_starts
    assert len(learn_config_payload(cfg, start_cell(grid, cfg), pipelined=True, walls=True, random_starts=True)) == 43
    want = assert_equals_model(board.learn(grid, cfg, window=4), grid, cfg)
    fixed, _ = learn_on("model", grid, dataclasses.replace(cfg, starts="fixed"))
    assert fixed.records != want.records


@pytest.mark.parametrize("ties,starts", [(False, False), (True, False), (False, True), (True, True)])
def test_info_says_which_options_the_bitstream_has(ties, starts):
    """INFO's agents byte (payload byte 20): the agents (1) in bits 0..5, bit 6 random ties, bit 7 exploring
    starts; the W byte is unchanged (16 | bit 6, the pipelined learner); INFO stays 26 bytes of protocol
    version 3. LEARN_CONFIG is 38 bytes, 39 with exploring starts (random_starts last); the old length is
    then LENGTH and a random_starts of 2 VALUE."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(2, 10, grid=grid)
    board = options_board(grid, cfg, ties, starts)
    raw = board.command(Command.INFO)
    assert len(raw) == 26 and raw[0] == 3
    assert raw[20] == 1 | (0x40 if ties else 0) | (0x80 if starts else 0) and raw[21] == 16 | 0x40
    info = Info.parse(raw)
    assert (info.agents, info.q_bits, info.pipelined, info.walls) == (1, 16, True, False)
    assert (info.random_ties, info.random_starts) == (ties, starts)
    payload = learn_config_payload(cfg, grid.start, pipelined=True, random_starts=starts)
    assert len(payload) == 38 + starts
    if starts:
        for data, code in ((payload[:-1], "LENGTH"), (payload[:-1] + b"\x02", "VALUE")):
            with pytest.raises(LinkError, match=code):
                board.command(Command.LEARN_CONFIG, data)
    board.command(Command.LEARN_CONFIG, payload)


def test_learn_config_carries_random_starts_and_the_fallback_cell(tmp_path):
    """With ``--starts random`` the driver's LEARN_CONFIG has ``random_starts`` 1 (its last byte) and the
    fallback cell, the first free cell in state order, on start_a/start_b (bytes 9 and 10: after lagged,
    episodes, max_steps), as the amaranth backend drives them; with --starts fixed the map's start and 0.
    The board runs such a map equal to the model."""
    path = tmp_path / "late_start.txt"
    path.write_text("OOTS\nTTOT\nTTTE\n")
    grid = load_map(str(path))
    cfg = LearnConfig.make(8, 15, rewards=PRESETS["warehouse"], grid=grid, starts="random", seed=9)
    fallback = grid.first_free()
    assert (fallback, grid.start) == ((0, 2), (0, 3))
    payload = learn_config_payload(cfg, start_cell(grid, cfg), pipelined=True, random_starts=True)
    assert (payload[9], payload[10], payload[-1]) == (*fallback, 1)
    fixed = dataclasses.replace(cfg, starts="fixed")
    payload = learn_config_payload(fixed, start_cell(grid, fixed), pipelined=True, random_starts=True)
    assert (payload[9], payload[10], payload[-1]) == (*grid.start, 0)
    assert_equals_model(options_board(grid, cfg, starts=True).learn(grid, cfg, window=4), grid, cfg)


@pytest.mark.parametrize("built,run,flag,says", [
    ({}, dict(ties="random"), "--ties random", f"without random ties.*{BUILD} --ties random"),
    ({}, dict(starts="random"), "--starts random", f"without exploring starts.*{BUILD} --starts random"),
    (dict(starts=True), dict(ties="random"), "--ties random", f"without random ties.*{BUILD} --ties random"),
    (dict(ties=True), dict(starts="random"), "--starts random", f"without exploring starts.*{BUILD} --starts random"),
    (dict(ties=True), {}, "--ties lowest", "built with random ties.*give --ties random"),
])
def test_a_bitstream_without_an_option_refuses_it(built, run, flag, says):
    """A run asking for an option its bitstream lacks (and --ties lowest on one built with random ties, a
    build parameter): exit 2 naming the flag and the build, after INFO and before anything else is sent."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(2, 10, grid=grid, **run)
    board = options_board(grid, cfg, **built)
    with pytest.raises(UserError, match=f"{flag}: .*{says}") as err:
        board.learn(grid, cfg)
    assert err.value.exit_status == 2 and board.commands == 1


@pytest.mark.parametrize("argv,flag", [
    (["--learner", "classic", "--ties", "random"], "--ties random: the board runs the classic learner"),
    (["--learner", "classic", "--starts", "random"], "--starts random: the board runs the classic learner"),
])
def test_board_learn_on_the_classic_bitstream_refuses_the_options(argv, flag, capsys):
    """``qaccel board learn --port sim --learner classic`` with an option: exit 2 naming it and the build."""
    status = main(["board", "learn", "--port", "sim", "--map", "thesis4x4", "--episodes", "2", *argv])
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and BUILD in err and "Traceback" not in err


def test_board_learn_command_with_both_options(capsys):
    """``qaccel board learn --port sim --learner pipelined --ties random --starts random --json`` simulates
    the bitstream built with both and equals the model."""
    argv = ["board", "learn", "--port", "sim", "--learner", "pipelined", "--map", "thesis4x4", "--episodes", "6",
            "--max-steps", "20", "--slippery", "--seed", "11", "--rewards", "warehouse", "--ties", "random",
            "--starts", "random", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(6, 20, rewards=PRESETS["warehouse"], slippery=True, seed=11, grid=grid, ties="random",
                           starts="random")
    want, _ = learn_on("model", grid, cfg)
    assert [Record.from_dict(d) for d in out["episodes"]] == want.records
    assert out["q"] == want.q.tolist() and out["policy"] == list(want.policy)


@pytest.mark.parametrize("argv,flag", [
    (["--ties", "random"], "--ties random: only the pipelined learner's bitstream is built with it"),
    (["--learn", "--learner", "classic", "--board", "ulx3s-25f", "--starts", "random"],
     "--starts random: only the pipelined learner's"),
])
def test_board_build_refuses_the_options_elsewhere(argv, flag, tmp_path, capsys):
    """The options on an inference top or the classic learner: exit 2 naming the flag, before any tool
    runs (an unknown value is argparse's exit 2, and :func:`build_board`'s own check's)."""
    if "--board" not in argv:
        argv = [*argv, "--board", "icebreaker"]
    status = main(["board", "build", "--map", "thesis4x4", *argv, "-o", str(tmp_path / "out")])
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
    assert not (tmp_path / "out" / "report.json").exists()
    with pytest.raises(UserError, match="--ties first: expected one of lowest, random"):
        check_options("plearner", "first", "fixed")


def test_clocks_below_the_ice40_pll_are_the_board_clock_divided():
    """Random ties reach about 9.5 MHz on the iCE40 (docs/board.md), below its PLL's least (16 MHz) and the
    12 MHz board clock: the iCEBreaker's default for them is 12 MHz / 2 in the fabric; an asked clock
    there is the fastest 12 / n not above it. Without random ties, and on the ECP5 (whose PLL goes lower),
    nothing changes."""
    ice, ecp = BOARDS["icebreaker"], BOARDS["ulx3s-25f"]
    ice_p, ecp_p = ice.platform(), ecp.platform()
    assert clock_plan(ice, ice_p, None, 16, 4, "plearner-ties") == (ClockDivider(12e6, 6e6, 2), 6e6)
    assert clock_plan(ice, ice_p, 9, 16, 4, "plearner-ties")[0].n == 2
    assert clock_plan(ice, ice_p, 5, 16, 4, "plearner") == (ClockDivider(12e6, 4e6, 3), 4e6)
    pll, hz = clock_plan(ice, ice_p, None, 16, 4, "plearner")
    assert pll.family == "ice40" and hz == pytest.approx(15.9375e6)
    assert clock_plan(ice, ice_p, 12, 16, 4, "plearner-ties") == (None, 12e6)
    pll, hz = clock_plan(ecp, ecp_p, 12.5, 16, 4, "learner")
    assert pll.family == "ecp5" and hz == pytest.approx(12.5e6)
    pll, hz = clock_plan(ecp, ecp_p, None, 1024, 4, "plearner-ties")
    assert pll.family == "ecp5" and hz == pytest.approx(20e6)


@pytest.mark.slow
def test_icebreaker_build_with_both_options_fits_and_meets_its_clock(tmp_path):
    """One real build (yowasp Yosys and nextpnr): thesis4x4's pipelined learner with random ties and
    exploring starts on the iCEBreaker fits the UP5K (logic cells, EBR) and meets its default clock, the
    board's 12 MHz divided by 2 in the fabric, by nextpnr's own report; the report records the options."""
    assert main(["board", "build", "--board", "icebreaker", "--map", "thesis4x4", "--learn", "--learner",
                 "pipelined", "--ties", "random", "--starts", "random", "--quiet", "-o", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["arch"] == "plearner" and (rep["ties"], rep["starts"]) == ("random", "random")
    assert rep["pll"]["n"] == 2 and rep["clock_mhz"] == 6 and rep["board_clock_mhz"] == 12
    nextpnr = json.loads((tmp_path / "nextpnr_report.json").read_text())
    util = nextpnr["utilization"]
    assert util["ICESTORM_LC"]["used"] == rep["logic_cells"] <= util["ICESTORM_LC"]["available"] == 5280
    assert util["ICESTORM_RAM"]["used"] == rep["brams"] <= 30
    clocks = nextpnr["fmax"]
    assert len(clocks) == 2 and all(c["achieved"] >= c["constraint"] for c in clocks.values())
    assert sorted(round(c["constraint"], 3) for c in clocks.values()) == [6, 12]      # the divided clock, the board's
    assert rep["timing_met"] and rep["fmax_mhz"] >= rep["clock_mhz"]
    assert (tmp_path / "qaccel_board.bin").stat().st_size > 100_000
