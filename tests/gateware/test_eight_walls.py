"""Walls, the wall reward, exploring starts and random ties on the eight-learner top (docs/spec.md
sections 9.7 and 11.1-11.3) against hand-worked runs and runs of the fixed-point model.

Each job compares every run's records, final table and saturation flag with the model run of its
seed, each learner's sequence of Q writes with the model's updates, and the cycle count with the
schedule of section 9.7, in which every exploring-start draw is a pass of its own (the draws are
counted by replaying the model's PRNG). A design built with an option but its input at 0 runs a
plain job as the design without it; the design without options has none of their ports.
"""

from dataclasses import replace

import numpy as np
import pytest
from amaranth.back import verilog
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.learn.eight import AGENTS, EightLearners
from qaccel.backends.amaranth import eight as amaranth_eight
from qaccel.backends.amaranth.eight import build, learn_eight_amaranth
from qaccel.backends.registry import backend as get_backend
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import GridMap, parse_map, random_map
from qaccel.maps.starts import exploring_start
from qaccel.pack import env_words
from qaccel.prng import START_DRAWS, agent_seed, start_cell, xorshift32
from qaccel.record import Record
from qaccel.runs.learning import first_learn_difference
from qaccel.tiles import Tile
from sw.learn import learn, learn_eight

from conftest import eight_bubbles, eight_schedule as schedule
from test_eight_learners import watch_writes


def draws_of(grid, cfg, seed, records):
    """``(draws, fallbacks)`` of a run seeded ``seed`` with exploring starts: its episodes' start draws
    (docs/spec.md section 11.2), replayed on the PRNG, which each of an episode's steps advances once."""
    x, draws, fallbacks = seed, 0, 0
    for rec in records:
        x, _, n = exploring_start(x, grid)
        draws += n
        fallbacks += n == START_DRAWS and not grid.is_free(*start_cell(x, grid.rows, grid.cols))
        for _ in range(rec.steps):
            x = xorshift32(x)
    return draws, fallbacks


def check(grid, cfg, runs=AGENTS, q_init=None, writes=True):
    """The top against ``runs`` model runs: results, cycles (draws and bubbles counted from the model)
    and, with ``writes``, each learner's Q write sequence. Returns (results, cycles, draws per run)."""
    want = learn_eight(grid, cfg, AGENTS, q_init, runs=runs)
    got, cycles = learn_eight_amaranth(grid, cfg, q_init, runs=runs)
    assert len(got) == runs
    for j in range(runs):
        diff = first_learn_difference(got[j], want[j])
        assert diff is None, f"run {j}: {diff}"
    traces, draws = [], []
    for j in range(runs):
        traces.append([])
        learn(grid, replace(cfg, seed=agent_seed(cfg.seed, j)), q_init, trace=traces[-1])
        draws.append(draws_of(grid, cfg, agent_seed(cfg.seed, j), want[j].records) if cfg.starts == "random"
                     else (0, 0))
    passes = [w.steps + d + eight_bubbles(grid, cfg, t) for w, (d, _), t in zip(want, draws, traces)]
    expected, taken = schedule(passes, grid.n_states, cfg.algo)
    assert cycles == expected
    if writes:
        got_writes, _, _ = watch_writes(grid, cfg, q_init, runs)
        for k in range(AGENTS):
            seq = []
            for i, j in enumerate(taken[k]):
                seq += [u for t in traces[j] for u in t.updates]
                if i + 1 < len(taken[k]):
                    seq += [(grid.state(a, b), None, 0) for a in range(grid.rows) for b in range(grid.cols)]
            assert got_writes[k] == seq, f"learner {k}: write sequence"
    return got, cycles, draws


def fixed(cfg, x):
    return int(round(x * 2 ** cfg.q_frac))


def test_hand_worked_walls_and_wall_reward():
    """Greedy (epsilon 0), no slip: every learner runs the same by hand. From S (0,0) of
    S W E / T T T, alpha 0.1, R_W = -0.5 (-8192 at F = 14): left is off the grid and right onto the
    wall, both blocked with m = 0 (the old row), each entry becoming (6554 * -8192) >> 16 = -820;
    episode 0 is cut after 2 steps on the start (S); episode 1 goes up (blocked, -820) then down to
    (1,0) (0); episode 2 goes down, then left off the grid from (1,0) (-820)."""
    grid = parse_map("SWE\nTTT")
    cfg = LearnConfig.make(3, 2, epsilon_start=0, epsilon_min=0, grid=grid)
    cfg = replace(cfg, r_wall=fixed(cfg, -0.5))
    got, cycles, _ = check(grid, cfg)
    q = np.zeros((6, 4), dtype=np.int64)
    q[0] = [-820, -820, -820, 0]
    q[3] = [-820, 0, 0, 0]
    for k, res in enumerate(got):
        assert res.records == [Record.of(0, Tile.S, 2, k), Record.of(1, Tile.T, 2, k), Record.of(2, Tile.T, 2, k)]
        assert (res.q == q).all() and not res.saturated
    assert cycles == 8 * 6 + 7 + 4


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_a_corridor_of_walls_blocks_every_other_move(algo):
    """Walls on both sides of a corridor and at its end: most moves are blocked (s' = s), the
    read-after-write case of section 9.2, with a wall reward, slip and 8 actions."""
    grid = parse_map("WWWWW\nSTTTE\nWWWWW")
    for n in (4, 8):
        cfg = LearnConfig.make(6, 14, algo=algo, seed=4, slippery=True, n_actions=n, grid=grid,
                               epsilon_start=0.5, rewards="indoor")
        check(grid, cfg)


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_exploring_starts_with_many_draws_and_the_fallback(algo):
    """One free cell in sixteen: many starts take several draws, some all sixteen and the fallback;
    each draw is a pass (the schedule counts them), and the runs equal the model's."""
    grid = parse_map("WWWW\nWOWW\nWWWW\nWWTE", random_starts=True)
    cfg = LearnConfig.make(12, 5, algo=algo, seed=2, slippery=True, grid=grid, starts="random")
    _, _, draws = check(grid, cfg)
    assert sum(f for _, f in draws) >= 2 and max(d for d, _ in draws) > 5 * cfg.episodes


def test_exploring_starts_on_a_map_without_walls_and_with_a_start():
    """Random starts need no walls; the start S is only one of the free cells (the fallback is the
    first free cell, not S)."""
    grid = parse_map("TTOT\nOTSE\nTTTO")
    for algo in ("q", "sarsa"):
        cfg = LearnConfig.make(10, 8, algo=algo, seed=9, slippery=True, grid=grid, starts="random")
        got, _, _ = check(grid, cfg)
        fixed_start = learn_eight(grid, replace(cfg, starts="fixed"), AGENTS)
        assert any(first_learn_difference(g, w) for g, w in zip(got, fixed_start))


def test_random_ties_differ_from_the_lowest_code_and_equal_the_model():
    """A zero table under a small epsilon is all ties: the drawn choice differs from the lowest code."""
    grid = parse_map("STT\nTWT\nTTE")
    for algo in ("q", "sarsa"):
        cfg = LearnConfig.make(6, 10, algo=algo, seed=5, grid=grid, epsilon_start=0.1, ties="random")
        got, _, _ = check(grid, cfg)
        lowest = learn_eight(grid, replace(cfg, ties="lowest"), AGENTS)
        assert any(first_learn_difference(g, w) for g, w in zip(got, lowest))


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_a_queue_of_runs_with_walls_starts_and_ties(algo):
    """Runs 8 and later start on cleared banks after a drain; their first pass is a draw."""
    grid = parse_map("TTWT\nTWTT\nTTWE\nOTTT", random_starts=True)
    cfg = LearnConfig.make(4, 9, algo=algo, seed=21, slippery=True, grid=grid, starts="random", ties="random",
                           epsilon_start=0.4, rewards="warehouse")
    cfg = replace(cfg, r_wall=-3 * 2 ** cfg.q_frac)
    _, free, _ = check(grid, cfg, runs=13)
    want = learn_eight(grid, cfg, AGENTS, runs=13)       # a slow consumer of records and rows: only time changes
    got, stalled = learn_eight_amaranth(grid, cfg, ready=0.4, runs=13)
    assert all(first_learn_difference(g, w) is None for g, w in zip(got, want)) and stalled > free


def test_the_option_inputs_at_zero_give_the_plain_design(monkeypatch):
    """A top built with exploring starts, random ties and walls, its ``random_starts`` and
    ``random_ties`` inputs 0, runs a plain job exactly as the top without them, cycle for cycle."""
    grid = parse_map("STOT\nTTTT\nOTTE")
    cfg = LearnConfig.make(5, 9, algo="sarsa", seed=3, slippery=True, grid=grid, epsilon_start=0.3)
    plain = learn_eight_amaranth(grid, cfg, runs=10)
    full = lambda g, c, q=None, settings=None: EightLearners(g.rows, g.cols, c.n_actions, c.q_bits, episode_bits=c.episode_bits,
                                              step_bits=c.step_bits, env_init=env_words(g), walls=True,
                                              random_starts=True, random_ties=True)
    monkeypatch.setattr(amaranth_eight, "build", full)
    got, cycles = learn_eight_amaranth(grid, cfg, runs=10)
    assert cycles == plain[1] and all(first_learn_difference(g, w) is None for g, w in zip(got, plain[0]))


def test_the_default_design_has_no_option_ports():
    """Without an option the top has none of their inputs and a 2-bit environment; each option adds
    exactly its own (docs/spec.md section 11: the design without them is unchanged)."""
    grid = parse_map("STE")
    cfg = LearnConfig.make(1, 1)
    plain = verilog.convert(build(grid, cfg), name="eight_top", emit_src=False)
    assert "r_wall" not in plain and "random_starts" not in plain and "random_ties" not in plain
    assert "input [1:0] env_wr__data" in plain
    walls = parse_map("SWE")
    full = replace(cfg, starts="random", ties="random", r_wall=-5)
    text = verilog.convert(build(walls, full), name="eight_top", emit_src=False)
    assert all(f"input {w}{name};" in text for w, name in (("[15:0] ", "r_wall"), ("", "random_starts"),
                                                           ("", "random_ties")))
    assert "input [2:0] env_wr__data" in text


@settings(max_examples=10, deadline=None)
@given(rows=st.integers(1, 4), cols=st.integers(2, 4), n=st.sampled_from([4, 8]), algo=st.sampled_from(["q", "sarsa"]),
       map_seed=st.integers(0, 2**32 - 1), density=st.sampled_from([0.2, 0.45]), episodes=st.integers(1, 5),
       max_steps=st.integers(1, 10), starts=st.sampled_from(["fixed", "random"]),
       ties=st.sampled_from(["lowest", "random"]), slippery=st.booleans(), eps=st.sampled_from([0.0, 0.2, 1.0]),
       q_bits=st.integers(4, 16), seed=st.integers(1, 2**32 - 1), data=st.data())
def test_random_wall_maps_equal_the_model(rows, cols, n, algo, map_seed, density, episodes, max_steps, starts, ties,
                                          slippery, eps, q_bits, seed, data):
    rng = np.random.default_rng(map_seed)
    grid = random_map(rows, cols, rng, density, obstacle=Tile.W)
    tiles = grid.tiles.copy()
    holes = (rng.random(tiles.shape) < 0.15) & (tiles == Tile.T)
    tiles[holes] = Tile.O                                    # a few holes among the walls
    grid = GridMap(tiles, grid.start, grid.name)
    lo, hi = q_range(q_bits)
    r = [data.draw(st.integers(lo, hi)) for _ in range(4)]
    cfg = LearnConfig.make(episodes, max_steps, algo=algo, seed=seed, slippery=slippery, n_actions=n, grid=grid,
                           epsilon_start=eps, epsilon_min=0, starts=starts, ties=ties, q_bits=q_bits, q_frac=q_bits - 2)
    cfg = replace(cfg, r_step=r[0], r_obstacle=r[1], r_goal=r[2], r_wall=r[3])
    check(grid, cfg, runs=data.draw(st.sampled_from([8, 9])), writes=False)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache-eight-walls")


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_verilator_and_icarus_equal_the_model_and_amaranth(cache, tmp_path, algo):
    """Both Verilog simulators through the backends (a wall map, exploring starts, random ties, a wall
    reward): the model's runs, and amaranth's cycles."""
    grid = parse_map("STWT\nTWTT\nTTWE", random_starts=True)
    cfg = LearnConfig.make(8, 12, algo=algo, seed=3, slippery=True, grid=grid, starts="random", ties="random",
                           epsilon_start=0.3, rewards="indoor")
    want = learn_eight(grid, cfg, AGENTS, runs=9)
    _, am_cycles = learn_eight_amaranth(grid, cfg, runs=9)
    for name in ("verilator", "iverilog"):
        b = get_backend(name, "eight")
        b.check("eight", grid, starts=cfg.starts, ties=cfg.ties, wall_reward=cfg.r_wall != cfg.r_step)
        options = {"cache": cache} if name == "verilator" else {"workdir": tmp_path / name}
        got, cycles = b.eight(grid, cfg, runs=9, **options)
        assert all(first_learn_difference(g, w) is None for g, w in zip(got, want)), name
        assert cycles == am_cycles, name
