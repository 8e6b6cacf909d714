"""The learner backends other than amaranth (iverilog, gate, verilator) with docs/spec.md section 11:
wall maps, exploring starts, random ties and a wall reward, bit for bit equal to the fixed-point model
(records, table, policy memory, saturation) and cycle for cycle equal to the amaranth simulation; the
verilator learner beyond the thesis sizes (section 11.6). Runs go through ``qaccel.runs.learning.learn_on``,
so the backends' feature check (``Backend.check``) is exercised too."""

from dataclasses import replace

import numpy as np
import pytest

from qaccel.backends.amaranth.learner import learn_amaranth
from qaccel.backends.iverilog.learner import learner_netlist
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig
from qaccel.maps import parse_map, random_map
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.tiles import Tile
from sw.learn import learn

WALL_MAP = "STTWT\nTWTTT\nTWOWT\nTTTWE"


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache")


def section11(grid, algo="q", seed=3, episodes=25, max_steps=14, rewards="warehouse", r_wall=-320, **kw):
    """Every section 11 option on: exploring starts, random ties, R_W (default -2.5 at the warehouse
    rewards' F = 7)."""
    cfg = LearnConfig.make(episodes, max_steps, algo=algo, grid=grid, seed=seed, rewards=rewards,
                           slippery=True, epsilon_decay=0.9, **kw)
    return replace(cfg, starts="random", ties="random", r_wall=r_wall)


@pytest.mark.parametrize("load", [False, True])
@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_iverilog_learner_on_a_wall_map(algo, load, tmp_path):
    grid = parse_map(WALL_MAP)
    cfg = section11(grid, algo)
    want = learn(grid, cfg)
    got, cycles = learn_on("iverilog", grid, cfg, workdir=tmp_path, load=load)
    assert first_learn_difference(got, want) is None
    assert cycles == learn_amaranth(grid, cfg)[1]


def test_iverilog_learner_walls_only_and_wall_reward_only(tmp_path):
    """Each option alone builds its own design (the others off), and each equals the model."""
    grid = parse_map(WALL_MAP)
    base = LearnConfig.make(20, 12, grid=grid, seed=6, rewards="warehouse", epsilon_decay=0.9)
    for cfg, g in ((base, grid), (replace(base, r_wall=-640), parse_map("STTT\nTOTE"))):
        got, _ = learn_on("iverilog", g, cfg, workdir=tmp_path / str(cfg.r_wall))
        assert first_learn_difference(got, learn(g, cfg)) is None


def test_verilator_learner_on_wall_maps(cache):
    """One build per design: runs of both algorithms and several seeds on the same map and options."""
    grid = parse_map(WALL_MAP)
    for algo, seed in (("q", 3), ("sarsa", 4), ("q", 99)):
        cfg = section11(grid, algo, seed)
        got, cycles = learn_on("verilator", grid, cfg, load=True, cache=cache)
        assert first_learn_difference(got, learn(grid, cfg)) is None
        assert cycles == learn_amaranth(grid, cfg)[1]


def test_verilator_learns_beyond_the_thesis_sizes_and_the_others_refuse(cache):
    """A 40x48 wall map (beyond 32x32): the verilator learner holds it (docs/spec.md section 11.6) and
    equals the model; amaranth, iverilog and gate refuse it before anything runs (exit 2)."""
    grid = random_map(40, 48, np.random.default_rng(11), 0.25, obstacle=Tile.W)
    cfg = section11(grid, episodes=12, max_steps=200)
    got, _ = learn_on("verilator", grid, cfg, load=True, cache=cache)
    assert first_learn_difference(got, learn(grid, cfg)) is None
    for name in ("amaranth", "iverilog", "gate"):
        with pytest.raises(UserError, match="40x48; the .* holds at most 32x32"):
            learn_on(name, grid, cfg)


def test_gate_level_learner_on_a_wall_map(tmp_path):
    """The OSU018 netlist of a small learner with every section 11 option (2x3 grid, W = 6) equals the
    model; a run without the options is refused on it (its r_wall and random_starts would float)."""
    grid = parse_map("SWO\nTTE")
    base = section11(grid, episodes=20, max_steps=12, rewards="thesis", r_wall=-5, q_bits=6, episode_bits=5,
                     step_bits=4)
    netlist = learner_netlist(grid, base, tmp_path / "synth")
    for algo in ("q", "sarsa"):
        cfg = replace(base, algo=algo)
        got, _ = learn_on("gate", grid, cfg, netlist=netlist, workdir=tmp_path / algo)
        assert first_learn_difference(got, learn(grid, cfg)) is None
    with pytest.raises(UserError, match="port random_starts, which this run"):
        learn_on("gate", grid, replace(base, starts="fixed"), netlist=netlist, workdir=tmp_path)
    with pytest.raises(UserError, match="port r_wall, which this run"):
        learn_on("gate", grid, replace(base, r_wall=base.r_step), netlist=netlist, workdir=tmp_path)
    with pytest.raises(UserError, match="env_wr__data is 3 bits; this run needs 2"):
        learn_on("gate", parse_map("STO\nTTE"), base, netlist=netlist, workdir=tmp_path)
