"""The learner gateware with docs/spec.md section 11 (walls, the wall reward R_W, exploring starts, random
ties) against the fixed-point model (sw/learn.py) and hand-worked cases.

Every run compares the records, the final Q-table, the policy memory, the saturation flag, the
sequence of Q updates and the per-step trace with the model, and the cycle count with
steps + draws + bubbles + depth + 1 (docs/spec.md section 9.6), the draws replayed here from the
PRNG with the rule of section 11.2 and the bubbles derived from the model's trace. The default
learner's Verilog is unchanged by the new parameters (checked against the design without them).
"""

import numpy as np
from amaranth.back import verilog as amaranth_verilog
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.learn.learner import QLearner
from gateware.learn.tie_break import TieBreak
from qaccel.backends.amaranth.learner import learn_amaranth
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import parse_map, random_map
from qaccel.memmap import MemMap
from qaccel.prng import START_DRAWS, start_cell, tie_index, xorshift32
from qaccel.runconfig import RunConfig
from qaccel.runs.learning import first_learn_difference
from qaccel.tiles import FREE, Tile
from sw.learn import learn
from sw.model import run as run_policy


def replay_starts(grid, cfg, records):
    """``(starts, draws)``: each episode's start and the total number of draws, replayed from the PRNG
    (one advance per draw, one per step) with the rule of docs/spec.md section 11.2."""
    if cfg.starts == "fixed":
        return [tuple(grid.start)] * len(records), 0
    x, starts, draws = cfg.seed, [], 0
    for rec in records:
        cell = None
        for _ in range(START_DRAWS):
            x = xorshift32(x)
            draws += 1
            a, b = start_cell(x, grid.rows, grid.cols)
            if int(grid.tiles[a, b]) in FREE:
                cell = (a, b)
                break
        starts.append(cell or grid.first_free())
        for _ in range(rec.steps):
            x = xorshift32(x)
    return starts, draws


def expected_bubbles(grid, cfg, trace, starts):
    """The bubbles of docs/spec.md section 9.6 from the model's trace. An update an episode's last step
    owes rides on the next episode -- on its first step when that reads the landing row (fixed starts),
    on its first draw with exploring starts -- so with exploring starts only the run's last episode
    can end in a bubble."""
    n, last, prev, pos = 0, cfg.episodes - 1, None, starts[0]
    for t in trace:
        before, after = pos, (t.a, t.b)
        bump = before == after                  # blocked: the grid's edge or a wall
        terminal = t.tile in (Tile.O, Tile.E)
        cut = t.step == cfg.max_steps and not terminal
        ends = terminal or cut
        rides = t.episode != last and (cfg.starts == "random" or after == tuple(grid.start))
        hazard = cfg.starts == "fixed" or t.episode == last
        if cfg.algo == "q":
            n += cut and not bump and not rides
        elif terminal:
            n += prev == (before, t.chosen) and hazard
        elif cut and bump:
            n += prev is not None and prev[0] == before and hazard
        elif cut:
            n += not rides
        prev = None if ends else (before, t.chosen)
        pos = starts[t.episode + 1] if ends and t.episode < last else after
    return n


def check(grid, cfg, q_init=None):
    """The model and the gateware agree in every respect; returns (hw result, model result, cycles)."""
    want_trace, got_trace = [], []
    want = learn(grid, cfg, q_init, trace=want_trace)
    got, cycles = learn_amaranth(grid, cfg, q_init, trace=got_trace)
    diff = first_learn_difference(got, want)
    assert diff is None, diff
    mm = MemMap(grid.rows, grid.cols)
    state = {mm.address(a, b): grid.state(a, b) for a in range(grid.rows) for b in range(grid.cols)}
    assert [(state[addr], c, v) for cyc in got_trace for addr, c, v in cyc.updates] == \
        [u for t in want_trace for u in t.updates]
    assert [(c.episode, c.step, c.a, c.b, c.chosen, c.executed, c.tile) for c in got_trace if c.step] == \
        [(t.episode, t.step, t.a, t.b, t.chosen, t.executed, t.tile) for t in want_trace]
    starts, draws = replay_starts(grid, cfg, want.records)
    bubbles = sum(c.bubble for c in got_trace)
    assert bubbles == expected_bubbles(grid, cfg, want_trace, starts)
    assert cycles == want.steps + draws + bubbles + mm.depth + 1
    return got, want, cycles


def config(grid, episodes, max_steps, **kw):
    """A LearnConfig of the warehouse rewards (R_T = -1 at F = 7: -128) with section 11 fields."""
    fields = {k: kw.pop(k) for k in ("starts", "ties", "r_wall") if k in kw}
    cfg = LearnConfig.make(episodes, max_steps, grid=grid, rewards="warehouse", **kw)
    return LearnConfig(**{**cfg.as_dict(), **fields})


# --- hand-worked cases ------------------------------------------------------------------------------------

def test_a_blocked_move_earns_r_wall_by_hand():
    """One step on "SWE": the table prefers right (code 1), into the wall; the agent stays on S, the
    record is (0, S, 1 step, reward 0), and with alpha = gamma = 1/2, R_W = -5, Q[S] = [0, 100, 0, 0]:
    t = -5 + (32768 * 100 >> 16) = 45, Q[S][1] = 100 + (32768 * (45 - 100) >> 16) = 100 - 28 = 72.
    A bump, so the now lane applies it: no bubble, cycles = 1 + depth (8: a row bit, two column bits) + 1."""
    grid = parse_map("SWE")
    cfg = LearnConfig(episodes=1, max_steps=1, q_bits=16, q_frac=7, alpha_q=32768, gamma_q=32768, eps0=0,
                      eps_min=0, r_step=-128, r_obstacle=0, r_goal=1000, r_wall=-5, seed=1)
    q0 = np.zeros((3, 4), dtype=np.int64)
    q0[0] = [0, 100, 0, 0]
    got, _, cycles = check(grid, cfg, q0)
    assert [(r.episode, r.last_tile, r.steps, r.reward) for r in got.records] == [(0, Tile.S, 1, 0)]
    assert got.q[0].tolist() == [0, 72, 0, 0] and not got.q[1:].any()
    assert cycles == 1 + 8 + 1


def test_the_wall_reward_also_rewards_an_edge_bump_on_a_map_without_walls():
    """"SE" with R_W = -5, alpha = 65535, gamma = 0: the zero table chooses left (code 0), a bump at the
    edge, rewarded R_W: Q[S][0] = (65535 * -5) >> 16 = -5; the row's maximum is then right's 0 (the
    lowest code of the tie of right, up, down), which reaches E: Q[S][1] = (65535 * 1000) >> 16 = 999."""
    grid = parse_map("SE")
    cfg = LearnConfig(episodes=1, max_steps=5, q_bits=16, q_frac=7, alpha_q=65535, gamma_q=0, eps0=0,
                      eps_min=0, r_step=-128, r_obstacle=0, r_goal=1000, r_wall=-5, seed=1)
    got, _, _ = check(grid, cfg)
    assert [(r.last_tile, r.steps, r.reward) for r in got.records] == [(Tile.E, 2, 1)]
    assert got.q[0].tolist() == [-5, 999, 0, 0]


def test_a_corridor_with_a_wall_and_a_goal_behind_it():
    """"TTT/SWE": E is behind the wall, reached only around it (up, right, right, down: 4 steps). The
    learned greedy path from S is exactly that detour, on the learner's own policy memory."""
    grid = parse_map("TTT\nSWE")
    got, _, _ = check(grid, config(grid, 60, 20, seed=4, epsilon_decay=0.9))
    path, (a, b) = [], (1, 0)
    for _ in range(4):
        action = got.policy[grid.state(a, b)] >> 16          # the action field above the W-bit value
        path.append(action)
        a, b = a + ((0, 0, -1, 1)[action]), b + ((-1, 1, 0, 0)[action])
    assert path == [2, 1, 1, 3] and (a, b) == (1, 2)


def test_a_walled_in_start_only_ever_bumps():
    """"SWE" and "SW/WE": every move from S is blocked (a wall or the edge), so every episode runs to
    the step limit on S, and every update is a blocked move's, rewarded R_W."""
    for text in ("SWE", "SW\nWE", "EWS"):
        grid = parse_map(text)
        for algo in ("q", "sarsa"):
            got, _, _ = check(grid, config(grid, 6, 5, algo=algo, seed=9, r_wall=-640))
            assert all((r.last_tile, r.steps) == (Tile.S, 5) for r in got.records)


def test_one_by_two_maps_with_random_starts_and_ties():
    """The 1x2 maps (a 1x2 map has no room for a wall beside its start and goal): exploring starts draw
    column ((r & 0xFFFF) * 2) >> 16 until it is the free one."""
    for text in ("TE", "ET", "SE", "ES"):
        grid = parse_map(text, random_starts=True)
        for algo in ("q", "sarsa"):
            check(grid, config(grid, 12, 4, algo=algo, seed=5, starts="random", ties="random", slippery=True))


def test_draws_fall_back_after_sixteen_on_a_nearly_walled_map():
    """An 8x8 map of walls but a free cell and a goal beside it: a draw is free with probability 1/64,
    so most episodes take all 16 draws and begin at the fallback, the first free cell."""
    rows = ["WWWWWWWW"] * 8
    rows[3] = "WWWWTEWW"
    grid = parse_map("\n".join(rows), random_starts=True)
    cfg = config(grid, 10, 6, seed=21, starts="random")
    _, want, cycles = check(grid, cfg)
    starts, draws = replay_starts(grid, cfg, want.records)
    assert draws > 8 * START_DRAWS and all(s == (3, 4) for s in starts)
    assert cycles == want.steps + draws + 64 + 1                    # Q-learning, E beside: no bubble


def test_random_ties_break_a_zero_table_by_the_prng():
    """The zero table is all ties: with --ties random the first greedy choice is tie_index(r, 4) of
    the first draw r (not the lowest code 0), exactly as the hardware takes it."""
    grid = parse_map("TTT\nTSE")
    cfg = config(grid, 1, 1, seed=12345, epsilon_start=0, epsilon_min=0, ties="random")
    _, want, _ = check(grid, cfg)
    trace = []
    learn(grid, cfg, trace=trace)
    assert trace[0].chosen == tie_index(xorshift32(12345), 4)


def test_the_learned_policy_runs_from_random_starts_on_the_same_learner():
    """Mode 1 after learning on a wall map: the learned policy from exploring starts (the policy memory
    keeps the lowest code of a tie) equals the inference model on the learned table."""
    grid = parse_map("STTW\nTWTT\nTTWE", random_starts=True)
    cfg = config(grid, 80, 16, seed=2, starts="random", ties="random", slippery=True, r_wall=-300)
    run = RunConfig.make(20, 16, epsilon=3000, seed=77, slippery=True, starts="random")
    got, _, records = learn_amaranth(grid, cfg, then_run=run)
    assert first_learn_difference(got, learn(grid, cfg)) is None
    q_float = got.q / 2 ** cfg.q_frac
    assert records == run_policy(grid, q_float, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery,
                                 starts="random")


def test_the_tie_break_block_alone():
    """TieBreak on rows full of ties against tie_index over the tied codes, exhaustively over r's bits."""
    rows = [[3, 3, 3, 3, 3, 3, 3, 3], [-1, 5, 5, -1, 5, 0, 5, 5], [0, 0, 0, 7, 0, 0, 0, 0], [-8, -8, 1, 1, -8, 1, 1, 1]]
    for n in (4, 8):
        dut = TieBreak(n, 4)

        async def bench(ctx):
            for row in rows:
                row = row[:n]
                tied = [c for c, v in enumerate(row) if v == max(row)]
                for bits in range(8):
                    ctx.set(dut.row, row)
                    ctx.set(dut.r, (bits << 16) | 0xFFF8FFFF & ~(7 << 16))
                    assert ctx.get(dut.choice) == tied[tie_index(bits << 16, len(tied))]
                    assert ctx.get(dut.max) == max(row)

        sim = Simulator(dut)
        sim.add_testbench(bench)
        sim.run()


def test_the_default_design_is_unchanged_by_the_new_parameters():
    """The parameters off give the same Verilog as the learner built without them."""
    for args in ((4, 4, 4, 16), (2, 3, 8, 6)):
        plain = amaranth_verilog.convert(QLearner(*args, trace=False), name="t", emit_src=False)
        off = amaranth_verilog.convert(QLearner(*args, trace=False, walls=False, wall_reward=False,
                                                random_starts=False, random_ties=False), name="t", emit_src=False)
        walls = amaranth_verilog.convert(QLearner(*args, trace=False, walls=True), name="t", emit_src=False)
        assert plain == off and plain != walls


# --- generated wall maps, random starts and ties ---------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(rows=st.integers(1, 5), cols=st.integers(1, 5), n=st.sampled_from([4, 8]),
       algo=st.sampled_from(["q", "sarsa"]), slippery=st.booleans(), map_seed=st.integers(0, 2**32 - 1),
       density=st.sampled_from([0.2, 0.4]), episodes=st.integers(1, 10), max_steps=st.integers(1, 14),
       q_bits=st.integers(4, 16), starts=st.sampled_from(["fixed", "random"]),
       ties=st.sampled_from(["lowest", "random"]), seed=st.integers(1, 2**32 - 1), with_init=st.booleans(),
       data=st.data())
def test_random_wall_runs_equal_the_model(rows, cols, n, algo, slippery, map_seed, density, episodes, max_steps,
                                          q_bits, starts, ties, seed, with_init, data):
    if rows * cols < 2:
        return
    rng = np.random.default_rng(map_seed)
    grid = random_map(rows, cols, rng, density, obstacle=Tile.W)
    lo, hi = q_range(q_bits)
    r_step, r_obstacle, r_goal, r_wall = (data.draw(st.integers(lo, hi)) for _ in range(4))
    cfg = LearnConfig(algo=algo, episodes=episodes, max_steps=max_steps, n_actions=n, q_bits=q_bits,
                      q_frac=q_bits - 2, alpha_q=data.draw(st.integers(1, 65535)),
                      gamma_q=data.draw(st.integers(0, 65535)), eps0=data.draw(st.integers(0, 65535)),
                      eps_min=data.draw(st.integers(0, 65535)), decay_q=data.draw(st.integers(0, 65535)),
                      r_step=r_step, r_obstacle=r_obstacle, r_goal=r_goal,
                      r_wall=data.draw(st.sampled_from([r_step, r_wall])), seed=seed, slippery=slippery,
                      starts=starts, ties=ties)
    q_init = rng.integers(lo, hi + 1, size=(grid.n_states, n)) if with_init else None
    check(grid, cfg, q_init)
