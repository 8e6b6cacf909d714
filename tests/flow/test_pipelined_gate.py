"""The pipelined learner on the gate backend (docs/spec.md 9.9): its OSU018 netlist with the cell models
under Icarus equals the fixed-point model and the RTL under Icarus -- records, table, policy, flag and
cycles -- on thesis4x4 exact and lagged (both depths), on a wall map with random ties and exploring
starts, and in the single-port form; ``qaccel learn --learner pipelined --backend gate`` equals
``--backend model``; a netlist built for another run is refused (exit 2, naming --netlist).

Small sizes keep the synthesis short (W = 8, 5-bit episode and 4-bit step counters); each design is
synthesised once, in a module fixture, and shared."""

import json
import re
from dataclasses import replace

import numpy as np
import pytest

from qaccel.backends.iverilog.pipelined_gate import pipelined_netlist
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, parse_map
from qaccel.rewards import Rewards
from qaccel.runs.learning import first_learn_difference, learn_on
from test_map_cli import status as run_cli

GRID = load_map("thesis4x4")
WALL_MAP = "STTW\nTWOT\nTTTE"
#: The sizes of every netlist here, and the run (a step penalty, so that the runs learn; 30 episodes
#: reach the goal exact and lagged, and the lags change the run).
SIZES = {"q_bits": 8, "episode_bits": 5, "step_bits": 4}
RUN = {"seed": 3, "alpha": 0.5, "gamma": 0.9, "epsilon_decay": 0.9}
REWARDS = Rewards(step=-0.25, obstacle=-1, goal=1)
#: The same run as ``qaccel learn`` options.
ARGV = ["learn", "--map", "thesis4x4", "--episodes", "30", "--max-steps", "14", "--q-bits", "8", "--episode-bits",
        "5", "--step-bits", "4", "--seed", "3", "--alpha", "0.5", "--gamma", "0.9", "--epsilon-decay", "0.9",
        "--reward-step", "-0.25", "--reward-obstacle", "-1", "--reward-goal", "1", "--json"]


def config(grid=GRID, lag=0, **kw):
    """The run of this file on ``grid`` with lag ``lag`` (``kw``: LearnConfig.make's, over :data:`RUN`)."""
    return LearnConfig.make(30, 14, grid=grid, lag=lag, **SIZES, **{"rewards": REWARDS, **RUN, **kw})


def assert_equals_model_and_rtl(got, cycles, grid, cfg, single_port=False, q_init=None):
    """The gate run ``(got, cycles)`` of ``cfg`` from ``q_init`` equals the model's and the RTL's (Icarus,
    images loaded through the host ports as on the netlist): records, table, policy, flag; cycles the RTL's."""
    assert first_learn_difference(got, learn_on("model", grid, cfg, q_init)[0]) is None
    rtl, rtl_cycles = learn_pipelined_iverilog(grid, cfg, q_init, lag=cfg.lag, load=True, single_port=single_port)
    assert got.records == rtl.records and np.array_equal(got.q, rtl.q)
    assert list(got.policy) == list(rtl.policy) and got.saturated == rtl.saturated
    assert cycles == rtl_cycles


@pytest.fixture(scope="module")
def exact(tmp_path_factory):
    """The exact run through the gate backend with no netlist: it synthesises the 3-stage design into
    ``workdir/synth`` first. ``(that netlist, result, cycles)``; the netlist serves lag 3 too."""
    work = tmp_path_factory.mktemp("pgate-exact")
    result, cycles = learn_on("gate", GRID, config(), learner="pipelined", workdir=work)
    return work / "synth" / "asic_flat.v", result, cycles


@pytest.fixture(scope="module")
def deep(tmp_path_factory):
    """The 5-stage design's netlist (lag 5)."""
    return pipelined_netlist(GRID, config(lag=5), tmp_path_factory.mktemp("pgate-lag5"), lag=5)


def wall_config(lag=0):
    """A slippery run on :data:`WALL_MAP` with random ties, exploring starts and R_W = -0.5."""
    grid = parse_map(WALL_MAP)
    return grid, config(grid, lag, slippery=True, seed=5, ties="random", starts="random",
                        rewards=replace(REWARDS, wall=-0.5))


@pytest.fixture(scope="module")
def walls(tmp_path_factory):
    """The walls form's netlist with random ties and exploring starts (3 stages: lag 0 and 3)."""
    grid, cfg = wall_config()
    return pipelined_netlist(grid, cfg, tmp_path_factory.mktemp("pgate-walls"))


def test_exact_run_synthesised_first(exact):
    """No netlist given: the gate backend synthesises the run's design and the run equals the model and
    the RTL; it learns (the goal reached, entries written)."""
    netlist, got, cycles = exact
    assert "module plearner_top(" in netlist.read_text()
    assert_equals_model_and_rtl(got, cycles, GRID, config())
    assert sum(r.reward for r in got.records) > 0 and np.count_nonzero(got.q) > 0


@pytest.mark.parametrize("lag", [3, 5])
def test_lagged_runs(lag, exact, deep, tmp_path):
    """Lag 3 on the exact run's netlist (``lagged`` = 1), lag 5 on the 5-stage one: each equals the model
    and the RTL, and is not the exact run (the lag changes the records)."""
    netlist = exact[0] if lag == 3 else deep
    cfg = config(lag=lag)
    got, cycles = learn_on("gate", GRID, cfg, learner="pipelined", netlist=netlist, workdir=tmp_path)
    assert_equals_model_and_rtl(got, cycles, GRID, cfg)
    assert got.records != exact[1].records


def test_from_a_starting_table(exact, tmp_path):
    """A lagged run from the exact run's table (``--qtable-init``: the rows written through ``q_wr``)
    with another seed equals the model and the RTL from that table."""
    q_init, cfg = exact[1].q, config(lag=3, seed=9)
    got, cycles = learn_on("gate", GRID, cfg, q_init, learner="pipelined", netlist=exact[0], workdir=tmp_path)
    assert_equals_model_and_rtl(got, cycles, GRID, cfg, q_init=q_init)
    assert not np.array_equal(got.q, learn_on("model", GRID, cfg)[0].q)     # the starting table matters


@pytest.mark.parametrize("lag", [0, 3])
def test_wall_map_with_random_ties_and_starts(lag, walls, tmp_path):
    grid, cfg = wall_config(lag)
    got, cycles = learn_on("gate", grid, cfg, learner="pipelined", netlist=walls, workdir=tmp_path)
    assert_equals_model_and_rtl(got, cycles, grid, cfg)
    assert len({r.steps for r in got.records}) > 1 and np.count_nonzero(got.q) > 0


def test_single_port_sarsa(tmp_path):
    """The single-port form of the SARSA design (both build parameters without a port; synthesised first
    by the backend) equals the model and the RTL."""
    cfg = config(algo="sarsa")
    got, cycles = learn_on("gate", GRID, cfg, learner="pipelined", single_port=True, workdir=tmp_path)
    assert_equals_model_and_rtl(got, cycles, GRID, cfg, single_port=True)


def test_cli_equals_model(exact, capsys):
    """``qaccel learn --learner pipelined --lag 3 --backend gate --netlist N`` exits 0 (checked against the
    model) and its JSON's records, table, policy and flag are those of ``--backend model``."""
    code, out, err = run_cli(ARGV + ["--lag", "3", "--learner", "pipelined", "--backend", "gate",
                                     "--netlist", str(exact[0])], capsys)
    assert code == 0, err
    got = json.loads(out)
    code, out, err = run_cli(ARGV + ["--lag", "3", "--backend", "model"], capsys)
    assert code == 0, err
    want = json.loads(out)
    assert (got["backend"], got["learner"], got["lag"]) == ("gate", "pipelined", 3)
    for key in ("episodes", "q", "policy", "saturated"):
        assert got[key] == want[key], key
    assert got["cycles"] == learn_pipelined_iverilog(GRID, config(lag=3), lag=3)[1]


@pytest.mark.parametrize("extra, message", [
    (["--lag", "5"], "its update pipeline has 3 stages .*--lag 5 runs on the 5-stage design"),
    (["--q-bits", "16"], "port r_step is 8 bits; this run needs 16 bits"),
    (["--episode-bits", "6"], "port episodes is 5 bits; this run needs 6 bits"),
    (["--ties", "random"], r"built without random ties; this run \(--ties random\) needs it"),
    (["--starts", "random"], r"no port random_starts; this run \(--starts random\) needs it"),
    (["--reward-wall", "-0.5"], "no port r_wall; this run"),
    (["--algo", "sarsa"], r"built without SARSA; this run \(--algo sarsa\) needs it"),
])
def test_cli_refuses_a_netlist_of_another_run(extra, message, exact, capsys):
    """Exit 2 before anything runs, naming --netlist and what the run needs."""
    code, _, err = run_cli(ARGV + ["--learner", "pipelined", "--backend", "gate", "--netlist", str(exact[0])] + extra,
                           capsys)
    assert code == 2 and f"--netlist {exact[0]}: " in err and "Traceback" not in err
    assert re.search(message, err), err


def test_refuses_the_other_forms_and_the_classic_netlist(exact, deep, walls, tmp_path):
    """The build parameters the netlist has and the run does not use are refused too, and a classic
    learner's netlist (module ``qlearner_top``)."""
    for grid, cfg, netlist, options, message in [
            (GRID, config(), deep, {}, "its update pipeline has 5 stages .*--lag 0 runs on the 3-stage"),
            (GRID, config(), exact[0], {"single_port": True}, "built without the single-port form"),
            (parse_map(WALL_MAP), wall_config()[1], exact[0], {}, r"no port r_wall; this run \(the walls form"),
            (GRID, replace(config(), r_wall=-32), walls, {}, "port random_starts, which this run"),
            (GRID, replace(config(), r_wall=-32, starts="random"), walls, {},
             r"built with random ties, which this run \(without --ties random\) does not use")]:
        with pytest.raises(UserError, match=message):
            learn_on("gate", grid, cfg, learner="pipelined", netlist=netlist, workdir=tmp_path, **options)
    classic = tmp_path / "classic.v"
    classic.write_text("module qlearner_top(clk, rst);\nendmodule\n")
    with pytest.raises(UserError, match="no module plearner_top, the pipelined learner's; it is the classic learner's"):
        learn_on("gate", GRID, config(), learner="pipelined", netlist=classic)
