"""The conveyor case, docs/spec.md section 13: the fixed-point model (sw.conveyor), the float reference
(sw.conveyor_env) and ``qaccel conveyor``.

The hand-worked steps derive their numbers in the comments from section 13.3; the hypothesis test holds
:func:`sw.conveyor.learn_conveyor` to an independent re-implementation of sections 13.2-13.4 written
below from the spec text (its own xorshift32, floor divisions, clamps and draws)."""

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qaccel.cli import main
from qaccel.errors import FieldError, UserError
from qaccel.prng import xorshift32
from sw.conveyor import (CAUGHT, OUT_OF_MOVES, REACHED, SEED_OBSTACLES, ConveyorConfig, ConveyorRewards, draw_worker,
                         learn_conveyor, parse_obstacles, transition)
from sw.conveyor_env import ConveyorEnv, curve_summary, greedy_frames, success_curves, train_conveyor, write_gif

LEFT, RIGHT, UP, DOWN = 0, 1, 2, 3


def cfg3(**kw):
    """A 3x3 grid, greedy (epsilon 0), alpha = gamma = 0.5, the seed's rewards at W = 16, F = 8."""
    base = dict(rows=3, cols=3, epsilon_start=0, epsilon_min=0, alpha_arm=0.5, alpha_part=0.5, gamma_arm=0.5,
                gamma_part=0.5, episodes=1)
    return ConveyorConfig.make(**{**base, **kw})


# ---------------------------------------------------------------- hand-worked steps (section 13.3)

def test_the_seed_numbers_in_fixed_point():
    c = ConveyorConfig.make()
    # section 13.5's table: F = 8 (50 <= 2^(14-8) = 64), alpha 0.1 -> 6553.6 -> 6554, 0.9 -> 58982.4 -> 58982
    assert (c.arm.q_frac, c.arm.alpha_q, c.part.alpha_q, c.arm.gamma_q) == (8, 6554, 58982, 65535)
    assert (c.arm.eps0, c.arm.decay_q, c.arm.eps_min) == (64881, 64881, 3277)
    assert (c.arm.r_step, c.arm.r_goal, c.part.r_goal, c.part.r_wall, c.arm.r_obstacle) == (-256, 12800, 12800,
                                                                                              -5120, -5120)
    assert (c.worker_rows, c.worker_cols, c.arm_start, c.arm_states, c.part_states) == (9, 9, (9, 0), 361, 361 ** 2)
    assert c.part.seed == 1 ^ 0x9E3779B9


def test_a_catch():
    c = cfg3()
    # arm at (1,0) bumps left and stays; the part moves down from (0,0) onto it: a catch, no reach
    t = transition(c, (1, 0), (0, 0), (2, 2), LEFT, DOWN)
    assert (t.arm, t.part, t.caught, t.reached) == ((1, 0), (1, 0), True, False)
    assert (t.arm_reward, t.part_reward) == ("catch", "caught")


def test_a_reach_and_a_catch_on_the_worker():
    c = cfg3()
    t = transition(c, (2, 0), (0, 0), (0, 1), UP, RIGHT)  # the part steps onto the worker at (0,1)
    assert (t.part, t.reached, t.caught, t.part_reward, t.arm_reward) == ((0, 1), True, False, "reach", "step")
    t = transition(c, (1, 1), (0, 0), (0, 1), UP, RIGHT)  # both land on the worker: the catch wins
    assert (t.reached, t.caught, t.part_reward, t.arm_reward) == (True, True, "caught", "catch")


def test_an_obstacle_sends_the_agent_back():
    c = cfg3(obstacles=((1, 0), (0, 1)))
    t = transition(c, (2, 0), (0, 0), (2, 2), UP, RIGHT)  # arm onto (1,0), part onto (0,1): both obstacles
    assert (t.arm, t.part, t.arm_hit, t.part_hit) == ((2, 0), (0, 0), True, True)
    assert (t.arm_reward, t.part_reward, t.ends) == ("obstacle", "obstacle", False)
    # the obstacle reward replaces even a catch's (the seed's order): both onto the obstacle (1,0)
    c = cfg3(obstacles=((1, 0),))
    t = transition(c, (2, 0), (0, 0), (2, 2), UP, DOWN)
    assert (t.caught, t.arm_reward, t.part_reward, t.arm, t.part) == (True, "obstacle", "obstacle", (2, 0), (0, 0))


def test_relative_state_clipped_at_the_edges():
    c = cfg3()
    t = transition(c, (2, 0), (0, 0), (2, 2), DOWN, UP)  # both push off the grid and stay
    assert (t.arm, t.part) == ((2, 0), (0, 0))
    # 3x3: Va = Vb = 2, offsets 5x5 = 25; arm - part = (2, 0) -> (2+2)*5 + (0+2) = 22
    assert c.arm_state((2, 0), (0, 0)) == 22
    # part: o(part - arm) * 25 + o(part - worker) = o(-2, 0) * 25 + o(-2, -2) = (0*5+2)*25 + 0 = 50
    assert c.part_state((0, 0), (2, 0), (2, 2)) == 50
    v = ConveyorConfig.make(rows=5, cols=5, view=1)  # view 1: offsets clamp to -1..1, 9 of them
    assert v.arm_states == 9 and v.part_states == 81
    assert v.arm_state((4, 0), (0, 3)) == v.offset_index(1, -1) == (1 + 1) * 3 + (-1 + 1) == 6


def test_the_move_budget_and_the_first_updates_by_hand():
    c = cfg3(episodes=2, max_moves=1, worker_rows=1, worker_cols=2)  # the box's one allowed cell: (0,1)
    steps = []
    res = learn_conveyor(c, trace=steps)
    # episode 0, greedy on zero tables: both take code 0 (left), bump and stay; 1 move is the budget.
    # arm: rho = -256, m = max Q[s'] = 0 (s' = s, read before the update), t = -256 + (32768 * 0 >> 16),
    # Q = 0 + (32768 * (-256 - 0)) >> 16 = -128; the part the same
    sa, sp = c.arm_state((2, 0), (0, 0)), c.part_state((0, 0), (2, 0), (0, 1))
    assert (steps[0].arm_action, steps[0].part_action) == (LEFT, LEFT)
    assert (steps[0].arm_update, steps[0].part_update) == ((sa, LEFT, -128), (sp, LEFT, -128))
    # episode 1: both rows are [-128, 0, 0, 0], so both go right: the arm to (2,1), the part onto the
    # worker (0,1): a reach. Both episodes end, m = 0: the part's Q = (32768 * 12800) >> 16 = 6400, the
    # arm's (32768 * -256) >> 16 = -128
    assert (steps[1].arm_action, steps[1].part_action, steps[1].step.arm, steps[1].step.part) == (RIGHT, RIGHT,
                                                                                                   (2, 1), (0, 1))
    assert (steps[1].arm_update, steps[1].part_update) == ((sa, RIGHT, -128), (sp, RIGHT, 6400))
    assert [(r.outcome, r.moves, r.worker, r.arm_return, r.part_return) for r in res.records] == [
        (OUT_OF_MOVES, 1, (0, 1), -256, -256), (REACHED, 1, (0, 1), -256, 12800)]
    assert res.q_arm[sa].tolist() == [-128, -128, 0, 0] and not res.saturated


def test_the_worker_from_the_first_draw_by_hand():
    # xorshift32(1): 1 ^ 1<<13 = 0x2001; ^ >>17 leaves it; ^ <<5 = 0x2001 ^ 0x40020 = 0x42021
    r = 0x42021
    assert xorshift32(1) == r
    # the seed's 9x9 box: a = ((r >> 16) * 9) >> 16 = (4 * 9) >> 16 = 0, b = (0x2021 * 9) >> 16 = 74025 >> 16 = 1
    res = learn_conveyor(ConveyorConfig.make(episodes=1, seed=1))
    assert res.records[0].worker == (0, 1)


def test_a_worker_drawn_on_a_start_is_drawn_again():
    c = ConveyorConfig.make(rows=2, cols=2)  # box 2x2; allowed: (0,1) and (1,1)
    # seed 1's draws: 0x42021 -> ((4 * 2) >> 16, (8225 * 2) >> 16) = (0,0), the part's start: again;
    # 0x4080601 -> ((1032 * 2) >> 16, (1537 * 2) >> 16) = (0,0): again; 0x9dcca8c5 -> ((40396 * 2) >> 16,
    # (43205 * 2) >> 16) = (1,1): the worker, third draw
    assert draw_worker(1, c) == (0x9DCCA8C5, (1, 1), 3)
    c = ConveyorConfig.make(rows=2, cols=2, worker_rows=1, worker_cols=2)  # only (0,1): b = (r & 0xFFFF) >> 15
    assert draw_worker(1, c) == (0x9DCCA8C5, (0, 1), 3)  # 8225, 1537 < 32768; 43205 >= 32768
    # an obstacle on (1,1) leaves (0,1) alone: seed 1 draws (0,0), (0,0), (1,1), then (0,1), the 4th
    c = ConveyorConfig.make(rows=2, cols=2, obstacles=((1, 1),))
    x, cell, draws = draw_worker(1, c)
    assert (x, cell, draws) == (0x1255994F, (0, 1), 4)


def test_parse_obstacles_and_the_seed_set():
    assert parse_obstacles("TTT\nOTF\n") == (2, 3, ((1, 0),))
    with pytest.raises(UserError, match="cell \\(0,2\\) is E"):
        parse_obstacles("TTE\nTTT\n")
    assert set(SEED_OBSTACLES) == {(y, x) for x, y in [[2, 2], [2, 7], [7, 2], [7, 7], [5, 5]]}  # the seed's (x,y)


@pytest.mark.parametrize("kw, field", [
    (dict(rows=1), "rows"), (dict(obstacles=((9, 0),)), "obstacles"), (dict(obstacles=((0, 0),)), "obstacles"),
    (dict(obstacles=((10, 0),)), "obstacles"), (dict(worker_rows=1, worker_cols=1), "worker_box"),
    (dict(rewards=ConveyorRewards(catch=500), q_frac=8), "rewards.catch"),
    (dict(rewards=ConveyorRewards(caught=-500), q_frac=8), "rewards.caught"),
    (dict(alpha_part=0), "alpha_part"), (dict(gamma_arm=1.5), "gamma_arm"), (dict(max_moves=0), "max_moves"),
    (dict(seed=0), "seed"), (dict(view=0), "view"), (dict(worker_rows=11), "worker_rows"),
])
def test_bad_config_names_the_field(kw, field):
    with pytest.raises(FieldError) as err:
        ConveyorConfig.make(**kw)
    assert err.value.field == field


def test_a_reward_must_be_finite():
    with pytest.raises(FieldError) as err:
        ConveyorRewards(reach=float("nan"))
    assert err.value.field == "rewards.reach"


# ---------------------------------------------------------------- an independent re-implementation

def ref_xorshift(x):
    x = (x ^ (x << 13)) % 2 ** 32
    x = x ^ (x >> 17)
    return (x ^ (x << 5)) % 2 ** 32


def ref_run(rows, cols, obstacles, box, view, max_moves, episodes, seed, w, f, alpha, gamma, eps, rew):
    """Sections 13.2-13.4 from the text: ``alpha``/``gamma`` (arm, part) 16-bit fractions, ``eps`` (e0,
    decay, e_min), ``rew`` integer (step, catch, caught, reach, obstacle). Returns (records, qa, qp)."""
    lo, hi = -2 ** (w - 1), 2 ** (w - 1) - 1
    va, vb = rows - 1, cols - 1
    if view is not None:
        va, vb = min(va, view), min(vb, view)
    n = (2 * va + 1) * (2 * vb + 1)

    def off(d):
        return (max(-va, min(va, d[0])) + va) * (2 * vb + 1) + max(-vb, min(vb, d[1])) + vb

    qa = np.zeros((n, 4), dtype=object)
    qp = np.zeros((n * n, 4), dtype=object)
    pstart, astart = (0, 0), (rows - 1, 0)
    banned = set(obstacles) | {pstart, astart}
    allowed = [(a, b) for a in range(box[0]) for b in range(box[1]) if (a, b) not in banned]
    xa, xp = seed, seed ^ 0x9E3779B9
    e0, decay, emin = eps
    e = e0
    step, catch, caught, reach, obst = rew
    records = []

    def pick(x, q, s):
        if x % 65536 < e:
            return (x // 65536) % 4
        row = list(q[s])
        return row.index(max(row))

    def upd(q, s, c, rho, m, al, ga):
        t = rho + (ga * m) // 65536
        v = q[s, c] + (al * (t - q[s, c])) // 65536
        q[s, c] = max(lo, min(hi, v))

    for ep in range(episodes):
        worker = None
        for _ in range(16):
            xa = ref_xorshift(xa)
            cell = ((xa // 65536) * box[0] // 65536, (xa % 65536) * box[1] // 65536)
            if cell in allowed:
                worker = cell
                break
        worker = worker or allowed[0]
        arm, part, moves, ra, rp = astart, pstart, 0, 0, 0
        while True:
            xa, xp = ref_xorshift(xa), ref_xorshift(xp)
            sa = off((arm[0] - part[0], arm[1] - part[1]))
            sp = off((part[0] - arm[0], part[1] - arm[1])) * n + off((part[0] - worker[0], part[1] - worker[1]))
            ca, cp = pick(xa, qa, sa), pick(xp, qp, sp)
            d = [(0, -1), (0, 1), (-1, 0), (1, 0)]
            arm = (max(0, min(rows - 1, arm[0] + d[ca][0])), max(0, min(cols - 1, arm[1] + d[ca][1])))
            part = (max(0, min(rows - 1, part[0] + d[cp][0])), max(0, min(cols - 1, part[1] + d[cp][1])))
            moves += 1
            got_reach, got_catch = part == worker, arm == part
            rho_a, rho_p = step, step
            if got_reach:
                rho_p = reach
            if got_catch:
                rho_a, rho_p = catch, caught
            if arm in obstacles:
                rho_a, arm = obst, astart
            if part in obstacles:
                rho_p, part = obst, pstart
            ra, rp = ra + rho_a, rp + rho_p
            sa2 = off((arm[0] - part[0], arm[1] - part[1]))
            sp2 = off((part[0] - arm[0], part[1] - arm[1])) * n + off((part[0] - worker[0], part[1] - worker[1]))
            end = got_catch or got_reach
            ma, mp = (0, 0) if end else (max(qa[sa2]), max(qp[sp2]))
            upd(qa, sa, ca, rho_a, ma, alpha[0], gamma[0])
            upd(qp, sp, cp, rho_p, mp, alpha[1], gamma[1])
            if end or moves == max_moves:
                out = CAUGHT if got_catch else REACHED if got_reach else OUT_OF_MOVES
                records.append((ep, out, moves, worker, ra, rp))
                e = max(emin, (e * decay) // 65536)
                break
    return records, qa.astype(np.int64), qp.astype(np.int64)


@st.composite
def conveyor_runs(draw):
    rows, cols = draw(st.integers(2, 4)), draw(st.integers(1, 4))
    cells = [(a, b) for a in range(rows) for b in range(cols) if (a, b) not in ((0, 0), (rows - 1, 0))]
    obstacles = draw(st.lists(st.sampled_from(cells), unique=True, max_size=2)) if cells else []
    box = (draw(st.integers(1, rows)), draw(st.integers(1, cols)))
    free = [(a, b) for a in range(box[0]) for b in range(box[1]) if (a, b) not in set(obstacles) | {(0, 0), (rows - 1, 0)}]
    if not free:
        box = (rows, cols)
        if not [c for c in cells if c not in obstacles]:
            obstacles = []
    rewards = ConveyorRewards(*(draw(st.integers(-8, 8)) / 2 for _ in range(5)))
    return dict(rows=rows, cols=cols, obstacles=tuple(obstacles), worker_rows=box[0], worker_cols=box[1],
                view=draw(st.sampled_from([None, 1, 2])), max_moves=draw(st.integers(1, 12)),
                episodes=draw(st.integers(1, 6)), seed=draw(st.integers(1, 2 ** 32 - 1)),
                alpha_arm=draw(st.sampled_from([0.1, 0.5, 0.9, 1.0])), alpha_part=draw(st.sampled_from([0.3, 0.9])),
                gamma_arm=draw(st.sampled_from([0.0, 0.5, 1.0])), gamma_part=draw(st.sampled_from([0.9, 1.0])),
                epsilon_start=draw(st.sampled_from([0.0, 0.5, 0.99])), epsilon_decay=0.9, epsilon_min=0.05,
                rewards=rewards, q_bits=draw(st.sampled_from([6, 16])), q_frac=draw(st.sampled_from([1, 3])))


@settings(max_examples=60)
@given(conveyor_runs())
def test_model_equals_an_independent_reimplementation(kw):
    try:
        c = ConveyorConfig.make(**kw)
    except FieldError:
        return  # a reward that does not fit 6 bits at F = 3 (the rule itself is tested above)
    res = learn_conveyor(c)
    r = kw["rewards"]
    ints = tuple(int(round(v * 2 ** c.arm.q_frac)) for v in (r.step, r.catch, r.caught, r.reach, r.obstacle))
    recs, qa, qp = ref_run(c.rows, c.cols, c.obstacles, (c.worker_rows, c.worker_cols), c.view, c.max_moves,
                           c.episodes, c.seed, c.arm.q_bits, c.arm.q_frac, (c.arm.alpha_q, c.part.alpha_q),
                           (c.arm.gamma_q, c.part.gamma_q), (c.arm.eps0, c.arm.decay_q, c.arm.eps_min), ints)
    assert [(x.episode, x.outcome, x.moves, x.worker, x.arm_return, x.part_return) for x in res.records] == recs
    assert np.array_equal(res.q_arm, qa) and np.array_equal(res.q_part, qp)


# ---------------------------------------------------------------- the float reference

def test_env_api_and_a_scripted_catch():
    c = cfg3()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*not having a spec")
        warnings.filterwarnings("ignore", message=".*reward returned by `step\\(\\)` must be a float")  # an (arm, part) array
        from gymnasium.utils.env_checker import check_env
        check_env(ConveyorEnv(c, render_mode="rgb_array"))
    env = ConveyorEnv(c, render_mode="rgb_array", cell=10)
    obs, info = env.reset(seed=0, options={"worker": (2, 2)})
    assert obs == {"arm": c.arm_state((2, 0), (0, 0)), "part": c.part_state((0, 0), (2, 0), (2, 2))}
    obs, r, term, trunc, info = env.step((UP, LEFT))  # arm to (1,0), part bumps at (0,0)
    assert r.tolist() == [-1.0, -1.0] and not term and not trunc
    obs, r, term, trunc, info = env.step((LEFT, DOWN))  # the part moves onto the arm: caught
    assert r.tolist() == [50.0, -20.0] and term and info["outcome"] == CAUGHT
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (3 * 10 + 1 + 16, 3 * 10 + 1, 3)
    with pytest.raises(ValueError, match="worker"):
        env.reset(options={"worker": (0, 0)})


def test_float_trainer_is_seeded_and_learns_the_seed_case():
    a, b = train_conveyor(episodes=30, seed=4), train_conveyor(episodes=30, seed=4)
    assert a.records == b.records and np.array_equal(a.q_arm, b.q_arm)
    runs = [train_conveyor(episodes=200, seed=s) for s in range(3)]
    s = curve_summary(success_curves(runs))
    at = {x["episodes"]: x for x in s["at"]}
    assert at[200]["seed_thesis"] == 0.95 and at[50]["seed_thesis"] == 0.84
    assert at[200]["mean"] > at[50]["mean"]  # it learns: the catch rate climbs with the episodes
    assert at[200]["min"] <= at[200]["mean"] <= at[200]["max"]


def test_greedy_gif(tmp_path):
    c = cfg3()
    q_arm, q_part = np.zeros((c.arm_states, 4)), np.zeros((c.part_states, 4))
    q_arm[:, UP] = 1  # the arm goes up, the part bumps left: the arm reaches (0,0) in two moves
    frames, outcome = greedy_frames(c, q_arm, q_part, worker=(2, 2), cell=8)
    assert outcome == CAUGHT and len(frames) == 3
    from PIL import Image
    write_gif(frames, tmp_path / "g.gif")
    assert Image.open(tmp_path / "g.gif").n_frames == 3


# ---------------------------------------------------------------- the command

def test_cli_writes_curve_and_gif(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["conveyor", "-o", str(out), "--episodes", "60", "--seeds", "2", "--rows", "4", "--cols", "4",
                 "--model", "fixed"]) == 0
    doc = json.loads((out / "curve.json").read_text())
    assert doc["seeds"] == [1, 2] and len(doc["success"]["mean"]) == 60 and doc["saturated"] == [False, False]
    runs = [learn_conveyor(ConveyorConfig.make(episodes=60, rows=4, cols=4, seed=s)) for s in (1, 2)]
    assert doc["success"]["mean"] == pytest.approx(np.mean([r.success() for r in runs], axis=0).tolist())
    assert (out / "curve.png").stat().st_size > 0 and (out / "catch.gif").stat().st_size > 0
    text = capsys.readouterr().out
    assert "seed thesis 84 %" in text and "success after   50 episodes" in text


@pytest.mark.parametrize("argv, flag", [
    (["--rows", "1"], "--rows 1"), (["--q-frac", "8", "--reward-catch", "500"], "--reward-catch 500"),
    (["--alpha-part", "2"], "--alpha-part 2"), (["--worker-box", "1,1"], "--worker-box 1,1"),
    (["--worker-box", "x"], "--worker-box 'x'"), (["--seeds", "0"], "--seeds 0"),
    (["--obstacles", "/nonexistent/map.txt"], "--obstacles /nonexistent"), (["--max-moves", "0"], "--max-moves 0"),
])
def test_cli_bad_input_exits_2_naming_the_flag(argv, flag, tmp_path, capsys):
    assert main(["conveyor", "-o", str(tmp_path / "x"), "--episodes", "2", "--seeds", "1"] + argv) == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err


def test_cli_obstacle_on_a_start(tmp_path, capsys):
    m = tmp_path / "m.txt"
    m.write_text("TTT\nOTT\n")  # (1, 0) is the arm's start on a 2-row grid
    assert main(["conveyor", "-o", str(tmp_path / "x"), "--obstacles", str(m), "--episodes", "2"]) == 2
    assert "--obstacles (1, 0): expected no obstacle on the arm's start" in capsys.readouterr().err
