"""The fixed-point learning model (sw.learn) and its contract (qaccel.learnconfig), docs/spec.md section 9.

The hand-worked cases below derive every number in the comments from the
rule of docs/spec.md section 9.2; they run greedy (e0 = e_min = 0) and not slippery, so
no PRNG value enters the arithmetic. The replay checks then hold the model to
the choice rule and the epsilon schedule on exploring, slippery runs.
"""

import math

import numpy as np
import pytest

from qaccel.errors import FieldError, UserError
from qaccel.learnconfig import (LearnConfig, default_q_frac, fraction16, next_epsilon, policy_words,
                                quantise_table, sat, update_value)
from qaccel.maps import load_map, parse_map
from qaccel.prng import explores, random_action, xorshift32
from qaccel.record import Record
from qaccel.rewards import PRESETS, Rewards
from qaccel.tiles import Tile
from qaccel.word import pack_word
from sw.learn import LearnStep, learn

S, T, O, E = Tile.S, Tile.T, Tile.O, Tile.E

#: Greedy, easy numbers: W = 16, F = 8 (1.0 = 256), alpha = gamma = 0.5 (32768), R_T = R_O = -1, R_E = +1.
HALF = dict(q_frac=8, alpha_q=32768, gamma_q=32768, eps0=0, eps_min=0, r_step=-256, r_obstacle=-256, r_goal=256)
#: Greedy with the thesis numbers: F = 14, alpha_q = 6554, gamma_q = 64881, R_E = 16384.
GREEDY = dict(eps0=0, eps_min=0)


def grid_of(text, start=None):
    return parse_map(text.replace("/", "\n"), "test", start)


def run(text, trace=True, q_init=None, **fields):
    grid = grid_of(text)
    steps = [] if trace else None
    return learn(grid, LearnConfig(**fields), q_init=q_init, trace=steps), steps


# --- the numbers --------------------------------------------------------------------------------------------

def test_fraction16_table_3_4():
    # docs/spec.md section 9.5: 0.1 * 65536 = 6553.6 -> 6554; 0.99 -> 64880.64 -> 64881;
    # 1.0 -> 65536 -> min(65535, .) = 65535; 0.01 -> 655.36 -> 655; 0.995 -> 65208.32 -> 65208.
    assert [fraction16(x) for x in (0.1, 0.99, 1.0, 0.01, 0.995, 0.0)] == [6554, 64881, 65535, 655, 65208, 0]
    # Round half to even: 0.5 -> 0, 1.5 -> 2, 2.5 -> 2 (units of 1/65536).
    assert [fraction16(k / 65536) for k in (0.5, 1.5, 2.5)] == [0, 2, 2]


def test_defaults_are_table_3_4():
    cfg = LearnConfig.make(10, 100)
    assert (cfg.alpha_q, cfg.gamma_q, cfg.eps0, cfg.eps_min, cfg.decay_q) == (6554, 64881, 65535, 655, 65208)
    assert (cfg.q_bits, cfg.q_frac, cfg.r_step, cfg.r_obstacle, cfg.r_goal) == (16, 14, 0, 0, 16384)
    assert cfg == LearnConfig(episodes=10, max_steps=100)
    assert (cfg.seed, cfg.algo, cfg.n_actions, cfg.slippery) == (1, "q", 4, False)


def test_default_q_frac():
    # max(|R|, 1) <= 2^(W-2-F): thesis 1 <= 2^(14-F) -> F = 14; warehouse 100 <= 128 = 2^(14-7) -> F = 7;
    # indoor 1000 <= 1024 = 2^(14-4) -> F = 4.
    assert [default_q_frac(16, PRESETS[p]) for p in ("thesis", "warehouse", "indoor")] == [14, 7, 4]
    assert [LearnConfig.make(1, 1, rewards=p).q_frac for p in ("thesis", "warehouse", "indoor")] == [14, 7, 4]
    assert LearnConfig.make(1, 1, rewards="warehouse").r_obstacle == -20 * 128
    # 0.5-magnitude rewards still count as 1 (the max with 1); W = 2 leaves only F = 0.
    assert default_q_frac(16, Rewards(0, 0, 0.5)) == 14 and default_q_frac(2, PRESETS["thesis"]) == 0
    # No F qualifies (7 > 2^(4-2)): F = 0, where 7 still fits 4 bits.
    assert LearnConfig.make(1, 1, q_bits=4, rewards=Rewards(-7, -7, 7)).q_frac == 0


def test_epsilon_schedule():
    cfg = LearnConfig.make(1000, 100)
    e, seq = cfg.eps0, []
    for _ in range(1000):
        seq.append(e)
        e = next_epsilon(e, cfg)
    # (65535 * 65208) >> 16 = 4273406280 >> 16 = 65207; then 64880, 64555 (docs/spec.md section 9.5).
    assert seq[:4] == [65535, 65207, 64880, 64555]
    assert seq.index(655) == 891 and seq[890] > 655 and set(seq[891:]) == {655}


def test_sat_and_update_value():
    assert [sat(x, 4) for x in (-9, -8, 7, 8, 0)] == [-8, -8, 7, 7, 0]
    cfg = LearnConfig(episodes=1, max_steps=1)  # alpha_q 6554, gamma_q 64881, W 16
    # docs/spec.md section 9.2 example: rho = 16384, m = 0: t = 16384, (6554 * 16384) >> 16 = 1638.
    assert update_value(0, 16384, 0, cfg) == (1638, False)
    # >> floors: rho = -1: t = -1, (6554 * -1) >> 16 = -1 (a truncating divide would give 0).
    assert update_value(0, -1, 0, cfg) == (-1, False)
    # gamma floors too: rho = 0, m = -1: t = (64881 * -1) >> 16 = -1; new = 0 + (6554 * -1) >> 16 = -1.
    assert update_value(0, 0, -1, cfg) == (-1, False)
    # Saturation: q = 32767, rho = 32767, m = 32767: t = 32767 + (64881 * 32767 >> 16) = 32767 + 32439 = 65206;
    # new = 32767 + (6554 * 32439 >> 16) = 32767 + 3244 = 36011 > 32767: clamped.
    assert update_value(32767, 32767, 32767, cfg) == (32767, True)
    # And below: t = -32768 + (64881 * -32768) >> 16 = -65209; new = -32768 - 3245 < -32768: clamped.
    assert update_value(-32768, -32768, -32768, cfg) == (-32768, True)


# --- hand-worked runs ---------------------------------------------------------------------------------------

def test_q_learning_bump_and_step_limit_by_hand():
    # Map S T E in one row, start (0,0); states 0, 1, 2. Greedy, HALF numbers, max_steps 6.
    # Each update here has t = -256 + (32768 * m) >> 16 and new = q + (32768 * (t - q)) >> 16.
    res, tr = run("STE", episodes=1, max_steps=6, **HALF)
    assert tr == [
        # 1: row 0 all 0 -> c = 0 (left, lowest code); bump: s' = s = 0, tile S, rho = -256.
        #    m = max Q[0] = 0 read before the write; t = -256; new = 0 + (32768 * -256) >> 16 = -128.
        LearnStep(0, 1, 0, 0, 0, 0, S, ((0, 0, -128),)),
        # 2: row 0 [-128, 0, 0, 0] -> c = 1 (right) to (0,1) T; m = max Q[1] = 0; Q[0][1] = -128.
        LearnStep(0, 2, 0, 1, 1, 1, T, ((0, 1, -128),)),
        # 3: row 1 all 0 -> c = 0 (left) back to (0,0) S; m = max Q[0] = 0 (Q[0][2], Q[0][3]); Q[1][0] = -128.
        LearnStep(0, 3, 0, 0, 0, 0, S, ((1, 0, -128),)),
        # 4: row 0 [-128, -128, 0, 0] -> c = 2 (up), a bump; m = max Q[0] = 0; Q[0][2] = -128.
        LearnStep(0, 4, 0, 0, 2, 2, S, ((0, 2, -128),)),
        # 5: c = 3 (down), a bump; m = max Q[0] = Q[0][3] = 0, the entry itself read before its write; -128.
        LearnStep(0, 5, 0, 0, 3, 3, S, ((0, 3, -128),)),
        # 6: row 0 all -128 -> c = 0, a bump, and steps == max_steps: the cut bootstraps.
        #    m = -128: t = -256 + (32768 * -128) >> 16 = -256 - 64 = -320;
        #    new = -128 + (32768 * (-320 + 128)) >> 16 = -128 - 96 = -224.
        LearnStep(0, 6, 0, 0, 0, 0, S, ((0, 0, -224),)),
    ]
    assert res.records == [Record(0, S, 6, 0)]
    assert res.q.tolist() == [[-224, -128, -128, -128], [-128, 0, 0, 0], [0, 0, 0, 0]]
    # Policy words (W = 16): row 0 argmax 1 (first -128), value -128 -> (1 << 16) | 0xFF80 = 130944;
    # row 1 argmax 1 (first 0) -> 65536; row 2 -> 0.
    assert res.policy == [130944, 65536, 0]
    assert (res.saturated, res.updates, res.steps) == (False, 6, 6)


def test_sarsa_pending_across_steps_by_hand():
    # The same map and numbers as above, SARSA, two episodes.
    res, tr = run("STE", episodes=2, max_steps=6, algo="sarsa", **HALF)
    assert tr == [
        # 1: c = 0 (row 0 all 0), bump to (0,0): not terminal, no cut: (0, 0, rho -256) is left pending.
        LearnStep(0, 1, 0, 0, 0, 0, S, ()),
        # 2: the choice is made on the table before the pending update: row 0 still all 0, c = 0.
        #    Pending (0,0) applied with m = Q[0][0] = 0 -- the same entry, read BEFORE its update:
        #    t = -256, Q[0][0] = -128. The bump leaves (0, 0, -256) pending again.
        LearnStep(0, 2, 0, 0, 0, 0, S, ((0, 0, -128),)),
        # 3: row 0 [-128, 0, 0, 0] -> c = 1. Pending (0,0) with m = Q[0][1] = 0: t = -256,
        #    Q[0][0] = -128 + (32768 * (-256 + 128)) >> 16 = -128 - 64 = -192. Right to (0,1): (0,1) pending.
        LearnStep(0, 3, 0, 1, 1, 1, T, ((0, 0, -192),)),
        # 4: row 1 all 0 -> c = 0. Pending (0,1) with m = Q[1][0] = 0: Q[0][1] = -128. Left to (0,0): (1,0) pending.
        LearnStep(0, 4, 0, 0, 0, 0, S, ((0, 1, -128),)),
        # 5: row 0 [-192, -128, 0, 0] -> c = 2. Pending (1,0) with m = Q[0][2] = 0: Q[1][0] = -128. Bump: (0,2) pending.
        LearnStep(0, 5, 0, 0, 2, 2, S, ((1, 0, -128),)),
        # 6: row 0 unchanged -> c = 2 again. Pending (0,2) with m = Q[0][2] = 0: Q[0][2] = -128.
        #    Bump, and steps == max_steps: SARSA bootstraps now with m = max Q[0] = 0 (Q[0][3]):
        #    t = -256, Q[0][2] = -128 + (32768 * -128) >> 16 = -192. Two updates of one entry in one step.
        LearnStep(0, 6, 0, 0, 2, 2, S, ((0, 2, -128), (0, 2, -192))),
        # Episode 1, nothing pending after the cut. Row 0 [-192, -128, -192, 0] -> c = 3, bump: (0,3) pending.
        LearnStep(1, 1, 0, 0, 3, 3, S, ()),
        # 2: c = 3 again; pending (0,3) with m = Q[0][3] = 0 -> Q[0][3] = -128; (0,3) pending again.
        LearnStep(1, 2, 0, 0, 3, 3, S, ((0, 3, -128),)),
        # 3: row 0 [-192, -128, -192, -128] -> c = 1 (lowest of the tie 1, 3). Pending (0,3) with
        #    m = Q[0][1] = -128: t = -256 - 64 = -320, Q[0][3] = -128 + (32768 * -192) >> 16 = -224.
        LearnStep(1, 3, 0, 1, 1, 1, T, ((0, 3, -224),)),
        # 4: row 1 [-128, 0, 0, 0] -> c = 1. Pending (0,1) with m = Q[1][1] = 0: Q[0][1] = -128 - 64 = -192.
        #    Right to (0,2) E, terminal: m = 0, t = 256, Q[1][1] = (32768 * 256) >> 16 = 128.
        LearnStep(1, 4, 0, 2, 1, 1, E, ((0, 1, -192), (1, 1, 128))),
    ]
    assert res.records == [Record(0, S, 6, 0), Record(1, E, 4, 1)]
    assert res.q.tolist() == [[-192, -192, -192, -224], [-128, 128, 0, 0], [0, 0, 0, 0]]
    # Row 0: argmax 0 (first -192) -> 0xFF40 = 65344; row 1: argmax 1, 128 -> 65536 + 128 = 65664.
    assert res.policy == [65344, 65664, 0]
    assert (res.saturated, res.updates, res.steps) == (False, 10, 10)


def test_start_next_to_goal_by_hand():
    # E S: start (0,1); greedy c = 0 (left) lands on E at once. Thesis numbers (F = 14, R_E = 16384).
    # Terminal: m = 0, t = 16384. Q[1][0]: 0 -> (6554 * 16384) >> 16 = 1638
    #   -> 1638 + (6554 * 14746) >> 16 = 1638 + 1474 = 3112 -> 3112 + (6554 * 13272) >> 16 = 3112 + 1327 = 4439.
    for algo in ("q", "sarsa"):
        res, tr = run("ES", episodes=3, max_steps=5, algo=algo, **GREEDY)
        assert [t.updates for t in tr] == [((1, 0, 1638),), ((1, 0, 3112),), ((1, 0, 4439),)]
        assert res.records == [Record(i, E, 1, 1) for i in range(3)]
        assert res.q.tolist() == [[0] * 4, [4439, 0, 0, 0]] and res.policy == [0, 4439]


def test_sarsa_terminal_and_episode_end_by_hand():
    # E T S: start (0,2), left twice reaches E. SARSA, thesis numbers.
    res, tr = run("ETS", episodes=2, max_steps=5, algo="sarsa", **GREEDY)
    assert tr == [
        # 1: c = 0 to (0,1) T, rho = 0: (2, 0, 0) pending.
        LearnStep(0, 1, 0, 1, 0, 0, T, ()),
        # 2: c = 0; pending (2,0) with m = Q[1][0] = 0: t = 0, stays 0. To E: terminal, Q[1][0] = 1638.
        LearnStep(0, 2, 0, 0, 0, 0, E, ((2, 0, 0), (1, 0, 1638))),
        # Episode 1 starts with nothing pending: step 1 applies nothing.
        LearnStep(1, 1, 0, 1, 0, 0, T, ()),
        # 2: pending (2,0) with m = Q[1][0] = 1638: t = 0 + (64881 * 1638) >> 16 = 1621,
        #    Q[2][0] = (6554 * 1621) >> 16 = 162; terminal: Q[1][0] = 1638 + 1474 = 3112.
        LearnStep(1, 2, 0, 0, 0, 0, E, ((2, 0, 162), (1, 0, 3112))),
    ]
    assert res.q.tolist() == [[0] * 4, [3112, 0, 0, 0], [162, 0, 0, 0]]


def test_q_learning_terminal_on_obstacle_by_hand():
    # O S E: from (0,1) greedy left lands on O: terminal, m = 0, rho = R_O = -256 (HALF):
    # t = -256, Q[1][0] = (32768 * -256) >> 16 = -128; the record is O with reward 0.
    res, tr = run("OSE", episodes=2, max_steps=5, **HALF)
    assert tr[0] == LearnStep(0, 1, 0, 0, 0, 0, O, ((1, 0, -128),))
    # Episode 1: row 1 [-128, 0, 0, 0] -> c = 1 (right) to E: m = 0, t = 256, Q[1][1] = 128.
    assert tr[1] == LearnStep(1, 1, 0, 2, 1, 1, E, ((1, 1, 128),))
    assert res.records == [Record(0, O, 1, 0), Record(1, E, 1, 1)]


def test_saturation_tiny_w_by_hand():
    # W = 4, F = 0 (range -8..7), alpha = gamma = 65535/65536, R_T = -7, greedy, on S T E, max_steps 6.
    # Steps 1-5 as in the bump case: each entry visited gets t = -7 + (65535 * 0) >> 16 = -7,
    # new = 0 + (65535 * -7) >> 16 = floor(-6.9999) = -7.
    # Step 6: row 0 all -7 -> c = 0, bump, m = -7: t = -7 + (65535 * -7) >> 16 = -14;
    # new = -7 + (65535 * -7) >> 16 = -14 < -8: clamped to -8, the run reports saturated.
    res, tr = run("STE", episodes=1, max_steps=6, q_bits=4, q_frac=0, alpha_q=65535, gamma_q=65535,
                  eps0=0, eps_min=0, r_step=-7, r_obstacle=-7, r_goal=7)
    assert [t.updates for t in tr] == [((0, 0, -7),), ((0, 1, -7),), ((1, 0, -7),), ((0, 2, -7),),
                                       ((0, 3, -7),), ((0, 0, -8),)]
    assert res.saturated
    # Policy words at W = 4: row 0 [-8, -7, -7, -7] -> (1 << 4) | (-7 & 15) = 16 + 9 = 25; row 1 [-7, 0, 0, 0] -> 16.
    assert res.policy == [25, 16, 0]
    # Five steps do not clamp.
    assert not run("STE", episodes=1, max_steps=5, q_bits=4, q_frac=0, alpha_q=65535, gamma_q=65535,
                   eps0=0, eps_min=0, r_step=-7, r_obstacle=-7, r_goal=7)[0].saturated


def test_saturation_from_the_reals():
    # W = 4 and rewards as large as fit (F = 0): the -7 per step drives returns past -8 on thesis4x4.
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(50, q_bits=4, rewards=Rewards(-7, -7, 7), grid=grid)
    assert cfg.q_frac == 0 and learn(grid, cfg).saturated
    assert not learn(grid, LearnConfig.make(50, grid=grid)).saturated


# --- maps ---------------------------------------------------------------------------------------------------

def test_bumps_a_wall_every_step():
    # A column S/T/E: with R_T = 0 and greedy, Q stays all zero, c = 0 (left) is a bump every step.
    res, tr = run("S/T/E", episodes=3, max_steps=7, **GREEDY)
    assert all((t.a, t.b, t.chosen, t.executed, t.tile) == (0, 0, 0, 0, S) for t in tr)
    assert all(t.updates == ((0, 0, 0),) for t in tr)
    assert res.records == [Record(i, S, 7, 0) for i in range(3)]
    assert not res.q.any() and res.policy == [0, 0, 0] and (res.updates, res.steps) == (21, 21)


def test_one_row_corridor_learns_right():
    # S T T T E with R_T = -1: zero start values are optimistic, so a greedy agent tries every
    # action and settles on right; the last episodes take the 4-step path.
    res, _ = run("STTTE", episodes=40, max_steps=50, **HALF)
    assert res.records[-1] == Record(39, E, 4, 1)
    assert [w >> 16 for w in res.policy[:4]] == [1, 1, 1, 1]


def test_step_limit_one():
    # max_steps 1: every episode is one step, cut (or terminal) at once: one update per step, nothing pending.
    grid = load_map("thesis4x4")
    for algo in ("q", "sarsa"):
        tr = []
        res = learn(grid, LearnConfig.make(200, 1, algo=algo, slippery=True, seed=5), trace=tr)
        assert [r.steps for r in res.records] == [1] * 200
        assert all(len(t.updates) == 1 and t.updates[0][:2] == (grid.state(*grid.start), t.chosen) for t in tr)
        assert res.updates == res.steps == 200


def test_sarsa_nothing_pending_across_episode_ends():
    # Every episode of SARSA ends with its own update applied (terminal or cut): the first step of
    # an episode never applies an update of the episode before, and no step is left without one at the end.
    grid = load_map("thesis4x4")
    tr = []
    res = learn(grid, LearnConfig.make(300, 12, algo="sarsa", slippery=True, seed=9), trace=tr)
    start = grid.state(*grid.start)
    ends = {r.last_tile for r in res.records}
    assert {S, T} & ends and O in ends  # both cuts and terminals happen
    for i, t in enumerate(tr):
        if t.step == 1:
            assert all(u[:2] == (start, t.chosen) for u in t.updates)
        last = i + 1 == len(tr) or tr[i + 1].step == 1
        if last:  # the episode's final update is its own
            assert t.updates and t.updates[-1][:2] == (_state_before(tr, i, grid), t.chosen)
    assert res.updates == res.steps  # one update per step, none lost at the ends


def _state_before(tr, i, grid):
    if tr[i].step == 1:
        return grid.state(*grid.start)
    return grid.state(tr[i - 1].a, tr[i - 1].b)


# --- the choice rule and the schedule, replayed on exploring runs -----------------------------------------

@pytest.mark.parametrize("algo,n_actions,slippery,seed", [("q", 4, True, 1), ("sarsa", 4, True, 3),
                                                          ("q", 8, False, 11), ("sarsa", 8, True, 12)])
def test_replay_choice_and_epsilon(algo, n_actions, slippery, seed):
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(150, 30, algo=algo, n_actions=n_actions, slippery=slippery, seed=seed,
                           epsilon_decay=0.97)
    tr = []
    res = learn(grid, cfg, trace=tr)
    q = np.zeros((grid.n_states, n_actions), dtype=np.int64)
    x, e, episode = cfg.seed, cfg.eps0, 0
    explored = 0
    for i, t in enumerate(tr):
        if t.episode != episode:  # one decay per record, applied after it
            episode, e = t.episode, next_epsilon(e, cfg)
        x = xorshift32(x)  # one draw per step
        s = _state_before(tr, i, grid)
        if explores(x, e):
            explored += 1
            assert t.chosen == random_action(x, n_actions)
        else:  # greedy on the table as it is before this step's updates
            assert t.chosen == int(np.argmax(q[s]))
        for state, action, value in t.updates:
            q[state, action] = value
        if algo == "q":
            assert [u[:2] for u in t.updates] == [(s, t.chosen)]
    assert 0 < explored < len(tr)
    assert np.array_equal(q, res.q)
    assert res.updates == sum(len(t.updates) for t in tr) and res.steps == len(tr)
    assert [(r.episode, r.steps) for r in res.records] == [(t.episode, t.step) for i, t in enumerate(tr)
                                                          if i + 1 == len(tr) or tr[i + 1].step == 1]


def test_policy_words_match_section_6():
    grid = load_map("thesis4x4")
    res = learn(grid, LearnConfig.make(300, slippery=True, grid=grid))
    assert res.policy == [pack_word(int(np.argmax(row)), int(row.max()), 16) for row in res.q]
    assert policy_words([[3, 5, 5, -1]], 8) == [(1 << 8) | 5]
    assert policy_words([[-1, -1, -2, -3]], 8) == [0xFF]


def test_q_init_continues_from_a_table():
    # Greedy and deterministic, a run from the table of one episode equals the second episode of one run.
    cfg1, cfg2 = (LearnConfig(episodes=n, max_steps=5, **GREEDY) for n in (1, 2))
    grid = grid_of("ES")
    first = learn(grid, cfg1)
    assert first.q.tolist() == [[0] * 4, [1638, 0, 0, 0]]
    assert learn(grid, cfg1, q_init=first.q).q.tolist() == learn(grid, cfg2).q.tolist() == [[0] * 4, [3112, 0, 0, 0]]
    with pytest.raises(ValueError):
        learn(grid, cfg1, q_init=np.zeros((2, 8), dtype=np.int64))


def test_deterministic_and_seeded():
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(200, slippery=True, grid=grid, seed=7)
    a, b = learn(grid, cfg), learn(grid, cfg)
    assert a.records == b.records and np.array_equal(a.q, b.q)
    c = learn(grid, LearnConfig.make(200, slippery=True, grid=grid, seed=8))
    assert a.records != c.records
    assert a.q.dtype == np.int64 and a.q.shape == (16, 4)


def test_learned_table_quality():
    """Slippery thesis4x4, Table 3.4 hyperparameters, W = 16, 10,000 episodes, seed 1: the learned table,
    read as q / 2^F, succeeds in at least 70% of 10,000 slippery greedy episodes (seed 2022)."""
    from sw.model import run as rollout
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(10_000, slippery=True, seed=1, grid=grid)
    res = learn(grid, cfg)
    assert not res.saturated and cfg.max_steps == 100
    records = rollout(grid, res.q / 2.0 ** cfg.q_frac, 10_000, 100, seed=2022, slippery=True)
    assert sum(r.reward for r in records) / 10_000 >= 0.70


# --- checking the inputs ------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs,field", [
    (dict(algo="dqn"), "algo"),
    (dict(episodes=0), "episodes"),
    (dict(episodes=2 ** 32), "episodes"),
    (dict(max_steps=0), "max_steps"),
    (dict(n_actions=5), "n_actions"),
    (dict(q_bits=1), "q_bits"),
    (dict(q_bits=33), "q_bits"),
    (dict(q_frac=16), "q_frac"),
    (dict(alpha_q=0), "alpha_q"),
    (dict(alpha_q=65536), "alpha_q"),
    (dict(gamma_q=-1), "gamma_q"),
    (dict(eps0=65536), "eps0"),
    (dict(decay_q=70000), "decay_q"),
    (dict(r_goal=32768), "r_goal"),
    (dict(r_step=-32769), "r_step"),
    (dict(seed=0), "seed"),
    (dict(seed=2 ** 32), "seed"),
    (dict(episodes=300, episode_bits=8), "episode_bits"),
    (dict(step_bits=0), "step_bits"),
    (dict(slippery=1), "slippery"),
])
def test_config_checks_its_fields(kwargs, field):
    with pytest.raises(FieldError) as err:
        LearnConfig(**{"episodes": 10, "max_steps": 10, **kwargs})
    assert err.value.field == field


def test_config_counter_widths():
    cfg = LearnConfig(episodes=300, max_steps=10)
    assert (cfg.episode_bits, cfg.step_bits) == (9, 8)
    assert LearnConfig(episodes=3, max_steps=10, episode_bits=2, step_bits=12).episode_bits == 2
    assert LearnConfig.make(10, 1000).step_bits == 10


@pytest.mark.parametrize("kwargs,field", [
    (dict(alpha=0), "alpha"), (dict(alpha=1.5), "alpha"), (dict(alpha=math.nan), "alpha"), (dict(alpha=1e-6), "alpha"),
    (dict(gamma=-0.1), "gamma"), (dict(gamma=1.01), "gamma"),
    (dict(epsilon_start=2), "epsilon_start"), (dict(epsilon_min=-1), "epsilon_min"),
    (dict(epsilon_decay=0), "epsilon_decay"), (dict(epsilon_decay=1.5), "epsilon_decay"),
    (dict(q_bits=1), "q_bits"), (dict(q_bits=40), "q_bits"), (dict(q_frac=16), "q_frac"), (dict(q_frac=-1), "q_frac"),
    (dict(rewards=Rewards(0, 0, 2), q_frac=14), "rewards.goal"),  # 2.0 at F = 14 is 32768: not 16 bits
    (dict(q_bits=4, rewards="indoor"), "rewards.goal"),
    (dict(q_frac=15), "rewards.goal"),
    (dict(rewards=Rewards(-1e300, 0, 1)), "rewards.step"),
    (dict(rewards="casino"), "rewards"),
    (dict(episodes=0), "episodes"), (dict(episodes=2 ** 32), "episodes"),
    (dict(max_steps=0), "max_steps"), (dict(max_steps=2 ** 32), "max_steps"), (dict(max_steps=None), "max_steps"),
    (dict(algo="dqn"), "algo"), (dict(seed=0), "seed"), (dict(n_actions=3), "n_actions"),
])
def test_make_checks_the_reals(kwargs, field):
    args = {"episodes": 10, "max_steps": 10, **kwargs}
    with pytest.raises(FieldError) as err:
        LearnConfig.make(args.pop("episodes"), **args)
    assert err.value.field == field


def test_make_takes_the_default_step_limit_from_the_grid():
    assert LearnConfig.make(1, grid=load_map("thesis4x4")).max_steps == 100
    assert LearnConfig.make(1, grid=load_map("frozenlake8x8")).max_steps == 200
    assert LearnConfig.make(1, grid=grid_of("S" + "T" * 9 + "/" + "T" * 9 + "E" + ("/" + "T" * 10) * 8)).max_steps == 400


def test_make_quantises_rewards_half_to_even():
    # F = 14: 0.5 / 16384 * 16384 = 0.5 -> 0; 1.5 / 16384 -> 2 (half to even).
    cfg = LearnConfig.make(1, 1, rewards=Rewards(step=0.5 / 16384, obstacle=1.5 / 16384, goal=1))
    assert (cfg.r_step, cfg.r_obstacle, cfg.r_goal) == (0, 2, 16384)
    assert cfg.rewards == Rewards(0, 2 / 16384, 1.0)


def test_quantise_table():
    q = quantise_table([[0.5, -2.0, 1.99993896484375, 0.5 / 16384]], 16, 14, "q.npy")
    assert q.dtype == np.int64 and q.tolist() == [[8192, -32768, 32767, 0]]
    assert quantise_table([[1.5 / 16384] * 4], 16, 14).tolist() == [[2] * 4]
    for bad, words in (([[0, 0, 0, 2.0]], ("q.npy", "[0, 3]", "2.0", "does not fit")),
                       ([[0, 0, -2.0001, 0]], ("q.npy", "[0, 2]")),
                       ([[0, math.nan, 0, 0]], ("q.npy", "[0, 1]", "nan")),
                       ([[0, 0, 0, 0], [math.inf, 0, 0, 0]], ("q.npy", "[1, 0]", "inf")),
                       ([[1e308, 0, 0, 0]], ("q.npy", "[0, 0]")),
                       ([[0, 0, 0]], ("q.npy", "shape")),
                       (np.array([["a"] * 4]), ("q.npy", "dtype"))):
        with pytest.raises(UserError) as err:
            quantise_table(bad, 16, 14, "q.npy")
        assert all(w in str(err.value) for w in words), str(err.value)
    with pytest.raises(UserError, match=r"shape \(1, 4\); expected \(16, 4\)"):
        quantise_table([[0] * 4], 16, 14, "q.npy", shape=(16, 4))
