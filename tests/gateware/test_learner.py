"""The learner gateware (gateware/learn/learner.py) against the fixed-point model (sw/learn.py).

Every run compares the records, the final Q-table, the policy memory read
back, the saturation flag, the sequence of Q updates and the per-step trace
with the model, and the cycle count with the bubble rule of docs/spec.md
section 9.6 derived here from the model's trace. The hazard cases are named
tests: a bump on every step (each choice depends on the update of the step
before, in the same row), a corridor, a start next to the goal, a step limit
of 1, SARSA across episode ends, a stalling consumer.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amaranth.sim import Simulator

from qaccel.backends.amaranth.learner import build, learn_amaranth, read_back, run_learner
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map, parse_map, random_map
from qaccel.memmap import MemMap
from qaccel.runconfig import RunConfig
from qaccel.tiles import Tile
from sw.learn import learn
from sw.model import run as run_policy


def expected_bubbles(grid, cfg, trace):
    """Cycles without a step that docs/spec.md section 9.6 spends, from the model's trace."""
    start = tuple(grid.start)
    n, pos, prev = 0, start, None          # prev: (state before, chosen) of the previous step, same episode
    last = cfg.episodes - 1
    for t in trace:
        before, after = pos, (t.a, t.b)
        bump = before == after
        terminal = t.tile in (Tile.O, Tile.E)
        cut = t.step == cfg.max_steps and not terminal
        if cfg.algo == "q":
            n += cut and not bump and (after != start or t.episode == last)
        else:
            if terminal:
                n += prev == (before, t.chosen)
            elif cut and bump:
                n += prev is not None and prev[0] == before
            elif cut:
                n += after != start or t.episode == last
        ends = terminal or cut
        prev = None if ends else (before, t.chosen)
        pos = start if ends else after
    return n


def check(grid, cfg, q_init=None, ready=None):
    """Run the model and the gateware; assert they agree in every respect; return (hw, model, cycles, bubbles)."""
    want_trace, got_trace = [], []
    want = learn(grid, cfg, q_init, trace=want_trace)
    got, cycles = learn_amaranth(grid, cfg, q_init, ready=ready, trace=got_trace)
    diff = first_learn_difference(got, want)
    assert diff is None, diff
    mm = MemMap(grid.rows, grid.cols)
    state = {mm.address(a, b): grid.state(a, b) for a in range(grid.rows) for b in range(grid.cols)}
    hw_updates = [(state[addr], c, v) for cyc in got_trace for addr, c, v in cyc.updates]
    assert hw_updates == [u for t in want_trace for u in t.updates]
    hw_steps = [(c.episode, c.step, c.a, c.b, c.chosen, c.executed, c.tile) for c in got_trace if c.step]
    assert hw_steps == [(t.episode, t.step, t.a, t.b, t.chosen, t.executed, t.tile) for t in want_trace]
    bubbles = sum(c.bubble for c in got_trace)
    assert bubbles == expected_bubbles(grid, cfg, want_trace)
    if ready is None:
        assert cycles == want.steps + bubbles + mm.depth + 1
    return got, want, cycles, bubbles


def fixed(cfg, x):
    return int(round(x * 2 ** cfg.q_frac))


# --- the hazard cases, by name ---------------------------------------------------------------------------

def test_bump_on_every_step():
    """From (0,0) of "SO/OE", left and up bump; a table that prefers them keeps the agent bumping,
    and the greedy choice alternates between the two as each update lowers the entry just used:
    every choice depends on the update of the step before, in the same row."""
    grid = parse_map("SO\nOE")
    cfg = LearnConfig.make(3, 40, epsilon_start=0, epsilon_min=0, rewards=None, seed=5, grid=grid)
    cfg = LearnConfig(**{**cfg.as_dict(), "r_step": -fixed(cfg, 0.25)})
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0] = [fixed(cfg, 1.0), -fixed(cfg, 1.0), fixed(cfg, 1.0), -fixed(cfg, 1.0)]  # left, right, up, down
    got, want, _, _ = check(grid, cfg, q0)
    trace = []
    learn(grid, cfg, q0, trace=trace)
    assert all((t.a, t.b) == (0, 0) for t in trace)               # every step a bump
    chosen = [t.chosen for t in trace]
    assert set(chosen) == {0, 2} and chosen != sorted(chosen)     # the choice alternates


def test_stale_row_would_differ():
    """The bump case of test_bump_on_every_step is a real hazard: choosing on the row as it was one
    update earlier (what a design without forwarding reads) gives a different action sequence."""
    grid = parse_map("SO\nOE")
    cfg = LearnConfig.make(1, 40, epsilon_start=0, epsilon_min=0, seed=5, grid=grid)
    cfg = LearnConfig(**{**cfg.as_dict(), "r_step": -fixed(cfg, 0.25)})
    from qaccel.learnconfig import update_value
    q = [fixed(cfg, 1.0), -fixed(cfg, 1.0), fixed(cfg, 1.0), -fixed(cfg, 1.0)]
    stale = list(q)
    stale_choices, prev_row = [], list(q)
    for _ in range(20):                                          # a one-cycle-late read of the row
        c = prev_row.index(max(prev_row))
        prev_row = list(stale)
        stale[c], _ = update_value(stale[c], cfg.r_step, max(stale), cfg)
        stale_choices.append(c)
    trace = []
    learn(grid, cfg, np.array([q, [0] * 4, [0] * 4, [0] * 4]), trace=trace)
    assert [t.chosen for t in trace[:20]] != stale_choices


def test_corridor_one_row():
    grid = parse_map("STTTTE")
    check(grid, LearnConfig.make(30, 20, epsilon_decay=0.9, seed=11, grid=grid))
    check(grid, LearnConfig.make(30, 20, algo="sarsa", epsilon_decay=0.9, seed=11, grid=grid))


def test_start_next_to_goal_and_obstacle():
    for text in ("SE", "ES", "OSE", "S\nE"):
        grid = parse_map(text)
        for algo in ("q", "sarsa"):
            check(grid, LearnConfig.make(25, 7, algo=algo, seed=3, slippery=True, grid=grid))


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_step_limit_of_one(algo):
    """Every episode is one step, cut by the limit: the bootstrap row is read in a bubble
    unless the agent landed on the start again."""
    grid = load_map("thesis4x4")
    _, want, _, bubbles = check(grid, LearnConfig.make(40, 1, algo=algo, seed=9, slippery=True))
    assert all(r.steps == 1 for r in want.records) and bubbles > 0


def test_sarsa_across_episode_ends():
    """SARSA leaves nothing pending at an episode end: many short episodes on a map full of holes."""
    grid = parse_map("STOT\nTOTT\nTTTO\nOTTE")
    for seed in (1, 2, 3):
        check(grid, LearnConfig.make(60, 12, algo="sarsa", seed=seed, slippery=True, grid=grid))


def test_stalling_consumer_changes_nothing_but_time():
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(30, 30, seed=4, slippery=True)
    _, _, free, _ = check(grid, cfg)
    _, _, stalled, _ = check(grid, cfg, ready=0.3)
    assert stalled > free


def test_saturation_is_reported():
    grid = parse_map("STE")
    cfg = LearnConfig(episodes=20, max_steps=9, q_bits=4, q_frac=0, r_goal=7, r_step=-8, r_obstacle=0,
                      alpha_q=65535, gamma_q=65535, seed=3)
    got, want, _, _ = check(grid, cfg)
    assert want.saturated and got.saturated


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_constant_hyperparameters_give_the_same_run(algo):
    """alpha_q and gamma_q as elaboration-time constants (QLearner(hyper=...)): the same records, table,
    policy; the alpha/gamma inputs are then ignored (the testbench still drives them)."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(150, 100, algo=algo, seed=8, slippery=True, rewards="warehouse")
    other = LearnConfig(**{**cfg.as_dict(), "alpha_q": 1, "gamma_q": 0})   # what the inputs are driven with
    dut = build(grid, cfg, constant_hyper=True)
    out = {}

    async def bench(ctx):
        out["records"], _, _ = await run_learner(ctx, dut, grid, other)
        out["q"], out["policy"] = await read_back(ctx, dut, grid)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    want = learn(grid, cfg)
    assert out["records"] == want.records and (out["q"] == want.q).all() and out["policy"] == want.policy
    assert (learn(grid, other).q != want.q).any()           # the inputs' values would have changed the table


def test_learned_policy_runs_on_the_same_learner():
    """After learning, mode 1 runs the policy memory the learner wrote (docs/spec.md sections 4 and 7)
    without any host write, and its records equal the inference model on the learned table."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(200, 100, seed=2, slippery=True)
    run = RunConfig.make(20, 100, epsilon=3000, seed=77, slippery=True)
    got, _, records = learn_amaranth(grid, cfg, then_run=run)
    q_float = got.q / 2 ** cfg.q_frac
    assert records == run_policy(grid, q_float, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery)


# --- random maps, tables and hyperparameters ------------------------------------------------------------

@settings(max_examples=40)
@given(rows=st.integers(1, 6), cols=st.integers(1, 6), n=st.sampled_from([4, 8]),
       algo=st.sampled_from(["q", "sarsa"]), slippery=st.booleans(), map_seed=st.integers(0, 2**32 - 1),
       episodes=st.integers(1, 12), max_steps=st.integers(1, 25), q_bits=st.integers(3, 16),
       alpha=st.integers(1, 65535), gamma=st.integers(0, 65535), eps0=st.integers(0, 65535),
       eps_min=st.integers(0, 65535), decay=st.integers(0, 65535), seed=st.integers(1, 2**32 - 1),
       with_init=st.booleans(), data=st.data())
def test_random_runs_equal_the_model(rows, cols, n, algo, slippery, map_seed, episodes, max_steps, q_bits,
                                     alpha, gamma, eps0, eps_min, decay, seed, with_init, data):
    if rows * cols < 2:
        return
    rng = np.random.default_rng(map_seed)
    grid = random_map(rows, cols, rng, 0.25)
    lo, hi = q_range(q_bits)
    rewards = [data.draw(st.integers(lo, hi)) for _ in range(3)]
    cfg = LearnConfig(algo=algo, episodes=episodes, max_steps=max_steps, n_actions=n, q_bits=q_bits,
                      q_frac=q_bits - 2, alpha_q=alpha, gamma_q=gamma, eps0=eps0, eps_min=eps_min,
                      decay_q=decay, r_step=rewards[0], r_obstacle=rewards[1], r_goal=rewards[2],
                      seed=seed, slippery=slippery)
    q_init = rng.integers(lo, hi + 1, size=(grid.n_states, n)) if with_init else None
    check(grid, cfg, q_init)
