# amaranth: UnusedElaboratable=no
"""``qaccel board build`` and ``qaccel board run`` from the command line: a real iCEBreaker build of
thesis4x4 (the bitstream exists and comes from a run that met timing, by nextpnr's own report), the
PLL dividers against the vendors' calculators, and bad input (exit 2 naming the flag)."""

import json
import re
import subprocess

import numpy as np
import pytest

from qaccel import tools
from qaccel.board.pll import ecp5_pll, ice40_pll
from qaccel.cli import main
from qaccel.errors import UserError
from qaccel.maps import load_map
from qaccel.qtable import from_gymnasium
from qaccel.record import Record
from qaccel.runconfig import RunConfig
from qaccel.runs.inference import run_model
from qaccel.thesis import FIG_3_9_GYM


def _tool(name, *args, cwd=None):
    return subprocess.run([tools.require(name), *args], cwd=cwd, capture_output=True, text=True,
                          check=True).stdout


@pytest.mark.parametrize("mhz", [16, 18, 20, 24, 30, 48, 62.5])
def test_ice40_pll_is_icepll(mhz):
    text = _tool("yowasp-icepll", "-i", "12", "-o", str(mhz))
    field = {k: int(re.search(rf"^{k}:\s+(\d+)", text, re.M).group(1)) for k in ("DIVR", "DIVF", "DIVQ",
                                                                              "FILTER_RANGE")}
    achieved = float(re.search(r"F_PLLOUT:\s+([\d.]+) MHz \(achieved\)", text).group(1))
    pll = ice40_pll(12e6, mhz * 1e6)
    assert (pll.divr, pll.divf, pll.divq, pll.filter_range) == tuple(field.values())
    assert abs(pll.out_hz / 1e6 - achieved) < 0.0006
    assert abs(pll.out_hz - 12e6 * (pll.divf + 1) / (pll.divr + 1) / 2 ** pll.divq) < 1


@pytest.mark.parametrize("mhz", [30, 40, 50, 62.5, 100])
def test_ecp5_pll_is_ecppll(mhz, tmp_path):
    _tool("yowasp-ecppll", "-i", "25", "-o", str(mhz), "-f", "pll.v", cwd=tmp_path)
    v = (tmp_path / "pll.v").read_text()
    par = {k: int(re.search(rf"\.{k}\((\d+)\)", v).group(1)) for k in ("CLKI_DIV", "CLKFB_DIV", "CLKOP_DIV",
                                                                      "CLKOP_CPHASE")}
    pll = ecp5_pll(25e6, mhz * 1e6)
    assert (pll.clki_div, pll.clkfb_div, pll.clkop_div, pll.clkop_cphase) == tuple(par.values())
    assert abs(pll.out_hz - 25e6 * pll.clkfb_div / pll.clki_div) < 1 and 400e6 <= pll.vco_hz <= 800e6


def test_pll_out_of_range_names_the_flag():
    with pytest.raises(UserError, match="--clock-mhz 300"):
        ice40_pll(12e6, 300e6)


@pytest.fixture(scope="module")
def icebreaker(tmp_path_factory):
    out = tmp_path_factory.mktemp("icebreaker")
    status = main(["board", "build", "--board", "icebreaker", "--map", "thesis4x4", "-o", str(out)])
    return status, out


def test_icebreaker_bitstream_met_timing(icebreaker):
    status, out = icebreaker
    assert status == 0
    rep = json.loads((out / "report.json").read_text())
    bitstream = out / "qaccel_board.bin"
    assert rep["bitstream"] == bitstream.name and rep["timing_met"] is True
    assert bitstream.stat().st_size > 100_000                      # an iCE40UP5K image is 104,090 bytes
    # nextpnr's own report: both clocks meet their constraints -- the accelerator's is the PLL's
    # clock, the link's the board's 12 MHz oscillator -- and the report gives each one's Fmax
    nextpnr = json.loads((out / "nextpnr_report.json").read_text())
    clocks = nextpnr["fmax"]
    assert len(clocks) == 2 and all(c["achieved"] >= c["constraint"] for c in clocks.values())
    # (nextpnr derives the PLL's output from the 12 MHz input's period in picoseconds: within 0.1 %)
    core, = (c for c in clocks.values() if abs(c["constraint"] - rep["clock_mhz"]) < 1e-3 * rep["clock_mhz"])
    link, = (c for c in clocks.values() if abs(c["constraint"] - 12) < 1e-3 * 12)
    assert rep["fmax_mhz"] == pytest.approx(core["achieved"], abs=1e-3)
    assert rep["link_fmax_mhz"] == pytest.approx(link["achieved"], abs=1e-3)
    assert rep["board_clock_mhz"] == 12 and rep["baud"] == pytest.approx(12e6 / 104) and rep["divisor"] == 104
    assert "PASS at" in (out / "qaccel_board.tim").read_text() and "FAIL" not in (out / "qaccel_board.tim").read_text()
    # the PLL is there, as the report says; the UART and LED pins are amaranth-boards' iCEBreaker ones
    assert rep["pll"] and nextpnr["utilization"]["ICESTORM_PLL"]["used"] == 1
    assert abs(12e6 * (rep["pll"]["divf"] + 1) / 2 ** rep["pll"]["divq"] / 1e6 - rep["clock_mhz"]) < 1e-6
    pcf = (out / "qaccel_board.pcf").read_text()
    for pin in ("6", "9", "11", "37", "35"):
        assert re.search(rf"^set_io \S+ {pin}$", pcf, re.M), pin
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["qaccel__board__timing_met"] == 1 and metrics["qaccel__board__fmax__mhz"] >= rep["clock_mhz"]
    assert metrics["qaccel__board__records_per_second"] == pytest.approx(rep["baud"] / 80)
    assert rep["logic_cells"] == nextpnr["utilization"]["ICESTORM_LC"]["used"] <= 5280


def test_icebreaker_two_agents_meet_the_thesis_clock(tmp_path):
    """The two-agent top on the iCEBreaker at its default clock: the PLL's nearest to the thesis's
    62.5 MHz from 12 MHz (62.25 MHz: icepll's choice), met for both clocks by nextpnr's own report."""
    assert main(["board", "build", "--board", "icebreaker", "--map", "thesis4x4", "--agents", "2",
                 "-o", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["agents"] == 2 and rep["timing_met"] and rep["clock_mhz"] == pytest.approx(62.25)
    nextpnr = json.loads((tmp_path / "nextpnr_report.json").read_text())
    assert len(nextpnr["fmax"]) == 2 and all(c["achieved"] >= c["constraint"] for c in nextpnr["fmax"].values())
    assert rep["fmax_mhz"] >= 62.25 and rep["link_fmax_mhz"] >= 12
    assert (tmp_path / "qaccel_board.bin").stat().st_size > 100_000


def test_ulx3s_bitstream_met_timing_at_the_thesis_clock(tmp_path):
    """ULX3S (ECP5 25F): thesis4x4 at its default clock, the thesis's 62.5 MHz from the 25 MHz oscillator."""
    assert main(["board", "build", "--board", "ulx3s-25f", "--map", "thesis4x4", "-o", str(tmp_path)]) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["timing_met"] and rep["clock_mhz"] == pytest.approx(62.5) and rep["fmax_mhz"] >= 62.5
    nextpnr = json.loads((tmp_path / "nextpnr_report.json").read_text())
    assert all(c["achieved"] >= c["constraint"] for c in nextpnr["fmax"].values())
    assert nextpnr["utilization"]["EHXPLLL"]["used"] == 1
    assert (tmp_path / "qaccel_board.bit").stat().st_size > 100_000
    lpf = (tmp_path / "qaccel_board.lpf").read_text()
    for site in ("M1", "L4", "B2", "C2", "G2"):
        assert f'SITE "{site}"' in lpf, site


def test_timing_failure_exits_1_and_sets_the_bitstream_aside(tmp_path, capsys):
    status = main(["board", "build", "--board", "icebreaker", "--map", "thesis4x4", "--clock-mhz", "90",
                   "-o", str(tmp_path)])
    assert status == 1
    assert "timing not met" in capsys.readouterr().err
    assert not (tmp_path / "qaccel_board.bin").exists() and (tmp_path / "qaccel_board.timing-failed.bin").is_file()
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["timing_met"] is False and rep["fmax_mhz"] < 90
    assert json.loads((tmp_path / "metrics.json").read_text())["qaccel__board__timing_met"] == 0


@pytest.mark.parametrize("argv,flag", [
    (["build", "--board", "nosuch", "--map", "thesis4x4"], "--board"),
    (["build", "--board", "icebreaker", "--map", "no/such/map.txt"], "no/such/map.txt"),
    (["build", "--board", "icebreaker", "--map", "thesis4x4", "--clock-mhz", "14"], "--clock-mhz"),
    (["build", "--board", "icebreaker", "--map", "thesis4x4", "--baud", "30000000"], "--baud"),
    (["build", "--board", "icebreaker", "--map", "thesis4x4", "--frame-timeout-ms", "0"], "--frame-timeout-ms"),
    (["build", "--board", "icebreaker", "--map", "thesis4x4", "--learn", "--learner", "classic"], "--learn"),
    (["build", "--board", "icebreaker", "--map", "thesis4x4", "--arch", "thesis", "--agents", "2"], "--agents"),
    (["build", "--board", "ulx3s-25f", "--map", "thesis4x4", "--learn", "--q-bits", "40"], "--q-bits"),
    (["run", "--port", "/dev/no-such-qaccel-port", "--map", "thesis4x4", "--qtable", "Q", "--episodes", "1",
      "--max-steps", "1"], "--port"),
    (["run", "--port", "sim", "--map", "thesis4x4", "--qtable", "no-such.npy", "--episodes", "1",
      "--max-steps", "1"], "no-such.npy"),
    (["run", "--port", "sim", "--map", "thesis4x4", "--qtable", "Q", "--episodes", "0", "--max-steps", "1"],
     "--episodes"),
    (["run", "--port", "sim", "--map", "thesis4x4", "--qtable", "Q", "--episodes", "1", "--max-steps", "1",
      "--window", "1"], "--window"),
    (["run", "--port", "sim", "--map", "thesis4x4", "--qtable", "Q", "--episodes", "1", "--max-steps", "1",
      "--rows", "-1"], "--rows -1"),
    (["run", "--port", "sim", "--map", "thesis4x4", "--qtable", "Q", "--episodes", "1", "--max-steps", "1",
      "--timeout", "0"], "--timeout 0"),
])
def test_bad_input_exits_2_naming_it(argv, flag, tmp_path, capsys, thesis_q):
    np.save(tmp_path / "Q.npy", thesis_q)
    argv = [str(tmp_path / "Q.npy") if a == "Q" else a for a in argv]
    if argv[0] == "build":
        argv += ["-o", str(tmp_path / "out")]
    try:
        status = main(["board", *argv])
    except SystemExit as exc:          # argparse's own refusal (a choice not offered)
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err


def test_run_on_the_simulated_board_equals_the_model(tmp_path, capsys, thesis_q):
    """``qaccel board run --port sim``: the command, the driver and the whole board design in the
    simulator; the thesis Fig 3.9 table, slippery."""
    np.save(tmp_path / "Q.npy", thesis_q)
    status = main(["board", "run", "--port", "sim", "--map", "thesis4x4", "--qtable", str(tmp_path / "Q.npy"),
                   "--episodes", "4", "--max-steps", "30", "--slippery", "--epsilon", "9000", "--seed", "7",
                   "--json"])
    assert status == 0
    out = json.loads(capsys.readouterr().out)
    grid = load_map("thesis4x4")
    want = run_model(grid, from_gymnasium(FIG_3_9_GYM), RunConfig.make(4, 30, 9000, 7, True))
    assert [Record.from_dict(d) for d in out["episodes"]] == want and out["backend"] == "board"
    assert out["cycles"] >= sum(r.steps for r in want) + 2


@pytest.mark.slow
def test_ulx3s_learner_bitstream_met_timing(tmp_path):
    """``--learn`` (the classic learner) on the ULX3S-25F for a 2x2 map (the learner's logic is the same at
    every size, its Q table in flip-flops; about a minute, thesis4x4 about 1.5): the learner's bitstream exists
    and comes from a run that met its default clock, by nextpnr's own report; INFO's sizes are the learner's
    (checked through the report's word bits: A + W)."""
    tiny = tmp_path / "tiny.txt"
    tiny.write_text("SF\nFE\n")
    out = tmp_path / "out"
    assert main(["board", "build", "--board", "ulx3s-25f", "--map", str(tiny), "--learn", "--learner", "classic",
                 "-o", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["arch"] == "learner" and rep["timing_met"] and rep["word_bits"] == 2 + 16
    assert rep["clock_mhz"] == pytest.approx(15.625) and rep["fmax_mhz"] >= rep["clock_mhz"]
    nextpnr = json.loads((out / "nextpnr_report.json").read_text())
    assert all(c["achieved"] >= c["constraint"] for c in nextpnr["fmax"].values())
    assert (out / "qaccel_board.bit").stat().st_size > 100_000
    assert "qaccel__board__load_q__seconds" in json.loads((out / "metrics.json").read_text())
