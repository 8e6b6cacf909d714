"""The software reference model (sw/model.py) on hand-worked cases and against
an independent, table-driven implementation of docs/spec.md sections 4-7."""

import numpy as np
from hypothesis import given, settings, strategies as st

from conftest import q_for_actions
from qaccel.tiles import Tile
from qaccel.record import Record
from qaccel.maps import load_map, parse_map, random_map
from sw.model import run

L, R, U, D = 0, 1, 2, 3  # 4-action codes


def rec(i, tile, steps):
    return Record.of(i, Tile[tile], steps)


def positions(trace):
    return [(s.a, s.b) for s in trace]


def test_thesis_table_greedy_never_leaves_start(thesis_q):
    # Fig 3.9, state 0: Gymnasium's Left (0.5428) is the largest -> bump forever.
    assert run(load_map("thesis4x4"), thesis_q, 5, 100) == [rec(i, "S", 100) for i in range(5)]


def test_bump_at_each_wall():
    grid = parse_map("TTT\nTST\nTTE")
    for action, wall in ((L, (1, 0)), (R, (1, 2)), (U, (0, 1)), (D, (2, 1))):
        trace = []
        recs = run(grid, q_for_actions(grid, 4, action), 1, 3, trace=trace)
        assert recs == [rec(0, "T", 3)]
        assert positions(trace) == [wall, wall, wall]  # one move, then two bumps


def test_diagonal_bump_at_a_corner_and_along_an_edge():
    grid = parse_map("STT\nTTT\nTTE")
    up_left = 1
    trace = []
    assert run(grid, q_for_actions(grid, 8, up_left), 1, 2, trace=trace) == [rec(0, "S", 2)]
    assert positions(trace) == [(0, 0), (0, 0)]
    # from (0, 1): up-left leaves the grid through the top edge -> a bump as a whole, no slide to (0, 0)
    trace = []
    run(grid.with_start((0, 1)), q_for_actions(grid, 8, up_left), 1, 1, trace=trace)
    assert positions(trace) == [(0, 1)]
    # down-right along the diagonal reaches the goal in 2 steps
    assert run(grid, q_for_actions(grid, 8, 5), 1, 10) == [rec(0, "E", 2)]


def test_obstacle_ends_the_episode_with_reward_0():
    grid = parse_map("STOE")
    assert run(grid, q_for_actions(grid, 4, R), 3, 10) == [rec(i, "O", 2) for i in range(3)]


def test_goal_reached_on_the_step_limit_counts_as_goal():
    grid = parse_map("STTE")
    assert run(grid, q_for_actions(grid, 4, R), 2, 3) == [rec(0, "E", 3), rec(1, "E", 3)]
    assert run(grid, q_for_actions(grid, 4, R), 1, 2) == [rec(0, "T", 2)]
    assert run(grid, q_for_actions(grid, 4, R), 1, 1) == [rec(0, "T", 1)]


def test_ties_in_a_q_row_take_the_lowest_code():
    grid = parse_map("TSE")
    q = np.zeros((3, 4))
    q[1] = [0.5, 0.5, 0.5, 0.5]  # tie -> left (0)
    assert run(grid, q, 1, 5) == [rec(0, "T", 5)]
    q[1] = [0.0, 0.7, 0.7, 0.0]  # tie right/up -> right (1)
    assert run(grid, q, 1, 5) == [rec(0, "E", 1)]


def test_start_given_explicitly():
    grid = parse_map("TTTE", start=(0, 1))
    assert run(grid, q_for_actions(grid, 4, R), 1, 10) == [rec(0, "E", 2)]
    grid = load_map("thesis4x4").with_start((3, 1))
    assert run(grid, q_for_actions(grid, 4, R), 1, 10) == [rec(0, "E", 2)]


def test_epsilon_one_hundred_percent_uses_prng_bits():
    # epsilon 65535 explores unless r & 0xFFFF == 0xFFFF; the random action is bits 16-17.
    from qaccel.prng import xorshift32
    grid = parse_map("TTT\nTST\nTTT\nTTE")
    trace = []
    run(grid, q_for_actions(grid, 4, L), 1, 4, epsilon=65535, seed=99, trace=trace)
    x = 99
    for s in trace:
        x = xorshift32(x)
        assert s.action == ((x >> 16) & 3 if (x & 0xFFFF) < 65535 else L)


def test_episodes_share_one_prng_stream():
    # A run of 2 episodes equals the first 2 records of a run of 3 (the PRNG is never reseeded).
    grid = load_map("thesis4x4")
    q = q_for_actions(grid, 4, D)
    three = run(grid, q, 3, 50, epsilon=20000, seed=5, slippery=True)
    assert run(grid, q, 2, 50, epsilon=20000, seed=5, slippery=True) == three[:2]


# ---- an independent implementation: precomputed transition tables, numpy PRNG ----

def spec_rollout(letters, start, q, episodes, max_steps, epsilon, seed, slippery, starts="fixed"):
    rows, cols = len(letters), len(letters[0])
    n = q.shape[1]
    if n == 4:
        delta = {0: (0, -1), 1: (0, 1), 2: (-1, 0), 3: (1, 0)}
        ring = [2, 1, 3, 0]  # up right down left
        ccw = {c: ring[(ring.index(c) + 3) % 4] for c in range(4)}
        cw = {c: ring[(ring.index(c) + 1) % 4] for c in range(4)}
    else:
        delta = dict(enumerate([(0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1)]))
        ccw = {c: (c - 1) % 8 for c in range(8)}
        cw = {c: (c + 1) % 8 for c in range(8)}
    nxt = {}
    for a in range(rows):
        for b in range(cols):
            for c, (da, db) in delta.items():
                t = (a + da, b + db)
                inside = 0 <= t[0] < rows and 0 <= t[1] < cols
                nxt[(a, b, c)] = t if inside and letters[t[0]][t[1]] != "W" else (a, b)
    best = [int(max(range(n), key=lambda c: (q[s, c], -c))) for s in range(rows * cols)]
    x = np.uint32(seed)
    out = []
    with np.errstate(over="ignore"):
        for ep in range(episodes):
            pos, k = start, 0
            if starts == "random":  # section 11.2: at most 16 draws, then the first free cell
                free = [(a, b) for a in range(rows) for b in range(cols) if letters[a][b] in "ST"]
                pos = free[0]
                for _ in range(16):
                    x ^= x << np.uint32(13); x ^= x >> np.uint32(17); x ^= x << np.uint32(5)
                    cell = ((int(x) // 65536) * rows // 65536, (int(x) % 65536) * cols // 65536)
                    if letters[cell[0]][cell[1]] in "ST":
                        pos = cell
                        break
            while True:
                x ^= x << np.uint32(13); x ^= x >> np.uint32(17); x ^= x << np.uint32(5)
                r = int(x)
                c = best[pos[0] * cols + pos[1]]
                if r % 65536 < epsilon:
                    c = (r // 65536) % n
                if slippery:
                    c = [c, ccw[c], cw[c]][((r >> 19) % 8192 * 3) // 8192]
                pos = nxt[(pos[0], pos[1], c)]
                k += 1
                t = letters[pos[0]][pos[1]]
                if t in "OE" or k == max_steps:
                    out.append(Record(ep, Tile[t], k, 1 if t == "E" else 0))
                    break
    return out


@settings(max_examples=150)
@given(rows=st.integers(1, 12), cols=st.integers(1, 12), n=st.sampled_from([4, 8]),
       seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 6), max_steps=st.integers(1, 300),
       epsilon=st.one_of(st.just(0), st.just(65535), st.integers(0, 65535)), slippery=st.booleans(),
       prng_seed=st.integers(1, 2**32 - 1), density=st.floats(0, 0.5))
def test_model_equals_independent_implementation(rows, cols, n, seed, episodes, max_steps,
                                                 epsilon, slippery, prng_seed, density):
    if rows * cols < 2:
        return
    rng = np.random.default_rng(seed)
    grid = random_map(rows, cols, rng, density)
    q = rng.normal(size=(grid.n_states, n))
    if rng.random() < 0.3:
        q = np.round(q)  # many ties
    want = spec_rollout(grid.letters(), grid.start, q, episodes, max_steps, epsilon, prng_seed, slippery)
    assert run(grid, q, episodes, max_steps, epsilon, prng_seed, slippery) == want


@settings(max_examples=100)
@given(rows=st.integers(1, 12), cols=st.integers(1, 12), n=st.sampled_from([4, 8]),
       seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 6), max_steps=st.integers(1, 100),
       epsilon=st.one_of(st.just(0), st.integers(0, 65535)), slippery=st.booleans(),
       prng_seed=st.integers(1, 2**32 - 1), density=st.floats(0, 0.6), starts=st.sampled_from(["fixed", "random"]))
def test_model_with_walls_and_exploring_starts_equals_independent_implementation(
        rows, cols, n, seed, episodes, max_steps, epsilon, slippery, prng_seed, density, starts):
    """docs/spec.md sections 11.1 and 11.2: walls block, each episode's start drawn from the PRNG."""
    if rows * cols < 2:
        return
    rng = np.random.default_rng(seed)
    grid = random_map(rows, cols, rng, density, obstacle=Tile.W)
    if rng.random() < 0.5:  # some obstacles too
        tiles = grid.tiles.copy()
        tiles[(rng.random(tiles.shape) < 0.1) & (tiles == Tile.T)] = Tile.O
        grid = type(grid)(tiles, grid.start, grid.name)
    q = np.round(rng.normal(size=(grid.n_states, n)))
    want = spec_rollout(grid.letters(), grid.start, q, episodes, max_steps, epsilon, prng_seed, slippery, starts)
    assert run(grid, q, episodes, max_steps, epsilon, prng_seed, slippery, starts=starts) == want
