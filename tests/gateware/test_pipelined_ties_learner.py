"""``--ties random`` (docs/spec.md 11.3) in the pipelined learner (gateware/learn/pipelined.py with
``random_ties=True``, section 9.9) against the fixed-point models: exact mode against sw/learn.py,
lagged against sw/lagged.py, with and without walls.

Every amaranth run compares the records, the table, the policy words, the saturation flag, the writes
(in step order), every step's cell and actions with the model's trace, and the cycles and stalls with
the cycle-by-cycle count of the walls tests (:func:`test_pipelined_walls_learner.expected_cycles`,
which is the no-walls count on a map without walls): random ties change which step is taken, never
the timing rules. Hand-worked cases check the choices against the draws worked out here; Icarus,
Verilator and ``qaccel learn`` run a tie-rich case too.
"""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelined_timing import assert_same_run, check_run
from test_pipelined_walls_learner import assert_cli_equals_model, with_rewards

from qaccel.actions import action_set
from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
from qaccel.backends.iverilog.pipelined_learner import learn_pipelined_iverilog
from qaccel.backends.learners import BOARD, BOARD_WALLS, check_learner
from qaccel.backends.verilator.pipelined_learner import learn_pipelined_verilator
from qaccel.errors import UserError
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import load_map, parse_map, random_map
from qaccel.prng import xorshift32
from qaccel.runs.learning import first_learn_difference, learn_on
from qaccel.tiles import Tile
from sw.lagged import learn_lagged


def ties(cfg):
    """``cfg`` with ``--ties random``."""
    return replace(cfg, ties="random")


def check(grid, cfg, lag, q_init=None):
    """:func:`pipelined_timing.check_run` of a ``--ties random`` run: (hw result, model result, hw steps)."""
    assert cfg.ties == "random"
    got, want, _, _, _, steps = check_run(grid, cfg, lag, q_init)
    return got, want, steps


def draws(seed, count):
    """The first ``count`` PRNG draws of a run seeded ``seed`` (each step advances first, section 9.2)."""
    out, x = [], seed
    for _ in range(count):
        x = xorshift32(x)
        out.append(x)
    return out


# --- hand-worked cases ----------------------------------------------------------------------------

@pytest.mark.parametrize("walls", [False, True])
@pytest.mark.parametrize("n_actions", [4, 8])
@pytest.mark.parametrize("lag", [0, 3, 5])
def test_zero_table_follows_the_draws(lag, n_actions, walls):
    """A zero table, every reward a step can earn 0 and no exploring: every row stays zero, so every
    step is a tie of all n actions and its choice is j = (((r >> 16) & 7) * n) >> 3 of its draw r; the
    walk (moves blocked by the edge and, in the walls form, by W) is worked out here from the choices."""
    text = "STWTTTT\nTTTTWTT\nWTTTTTT\nTTTTTTE" if walls else "STTTTTT\nTTTTTTT\nTTTTTTT\nTTTTTTE"
    grid = parse_map(text)
    cfg = LearnConfig.make(2, 4, epsilon_start=0, epsilon_min=0, seed=0x2545F491, n_actions=n_actions, grid=grid)
    cfg = ties(with_rewards(cfg, r_step=0, r_wall=0))        # E needs 9 moves: never reached in 4 steps
    got, want, steps = check(grid, cfg, lag)
    choices = [(((r >> 16) & 7) * n_actions) >> 3 for r in draws(cfg.seed, 8)]
    assert [c.chosen for c in steps] == [c.executed for c in steps] == choices
    assert len(set(choices)) > 1                               # not what the lowest code would give (all 0)
    deltas, pos, shown = action_set(n_actions).deltas, None, []    # shown: the trace's cell (a wall's if blocked)
    for i, c in enumerate(choices):
        pos = grid.start if i % 4 == 0 else pos
        a, b = pos[0] + deltas[c][0], pos[1] + deltas[c][1]
        if not (0 <= a < grid.rows and 0 <= b < grid.cols):
            shown.append(pos)                                  # the edge: a bump, no wall cycle
        elif grid.tiles[a, b] == Tile.W:
            shown.append((a, b))
        else:
            pos = (a, b)
            shown.append(pos)
    assert [(c.a, c.b) for c in steps] == shown
    assert not got.q.any() and [r.steps for r in got.records] == [4, 4]    # the step limit, not E


def seed_with_tie_bit(bit):
    """A seed whose first draw has bit 18 = ``bit``: of two tied actions, j = ((r >> 16) & 7) * 2 >> 3."""
    seed = 1
    while (xorshift32(seed) >> 18) & 1 != bit:
        seed += 1
    return seed


@pytest.mark.parametrize("bit", [0, 1])
@pytest.mark.parametrize("lag", [0, 3, 5])
def test_two_maxima_in_the_start_row(lag, bit):
    """The start row [0, 7, 7, 0] (right and up tied), all else 0, no exploring, 1-step episodes with
    rewards 0: episode 1 takes right (j = 0) or up (j = 1) by bit 18 of its draw, and that entry becomes
    7 + ((alpha_q * -7) >> 16) (m = 0: its landing row is zero). Exact, episode 2 sees the write (from
    the start row register) and takes the other, now the only maximum; lagged (D >= 1) it still reads
    the initial row and the tie is broken by its own draw."""
    grid = parse_map("TTT\nTST\nTTE")
    cfg = LearnConfig.make(2, 1, epsilon_start=0, epsilon_min=0, seed=seed_with_tie_bit(bit), grid=grid)
    cfg = ties(with_rewards(cfg, r_step=0))
    s = grid.state(*grid.start)
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[s, 1] = q0[s, 2] = 7                                    # right, up
    got, _, steps = check(grid, cfg, lag, q0)
    first = (1, 2)[bit]
    r2 = draws(cfg.seed, 2)[1]
    second = 3 - first if lag == 0 else (1, 2)[(r2 >> 18) & 1]
    assert [c.chosen for c in steps] == [first, second]
    expect = q0.copy()
    for c in (first, second):
        expect[s, c] = 7 + ((cfg.alpha_q * -7) >> 16)
    assert got.q.tolist() == expect.tolist()


def seed_with_tie_bits(bit):
    """A seed whose first two draws both have bit 18 = ``bit``."""
    seed = 1
    while any((r >> 18) & 1 != bit for r in draws(seed, 2)):
        seed += 1
    return seed


@pytest.mark.parametrize("bit", [0, 1])
def test_bump_breaks_the_tie_in_the_patched_row(bit):
    """Exact: the start in the top-left corner with its row [7, 0, 7, 0] (left and up tied, both bumps),
    no exploring, R_T = 0. Step 1 takes left (j = 0) or up (j = 1); a bump, so m = 7 (the row before its
    write), t = (gamma_q * 7) >> 16 = 6 and the entry becomes 7 + ((alpha_q * -1) >> 16) = 6. Step 2
    waits for that write and reads the row in the cycle after it, through the RAM's forward patch:
    the other action is now the only maximum, though its own draw would repeat step 1's choice on the
    row before the patch. It becomes 6 the same way (m = 7 again)."""
    grid = parse_map("STT\nTTE")
    cfg = LearnConfig.make(1, 2, epsilon_start=0, epsilon_min=0, seed=seed_with_tie_bits(bit), grid=grid)
    cfg = ties(with_rewards(cfg, r_step=0))
    assert ((cfg.gamma_q * 7) >> 16) == 6 and (cfg.alpha_q * -1) >> 16 == -1
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0, 0] = q0[0, 2] = 7                                    # left, up
    got, _, steps = check(grid, cfg, 0, q0)
    first = (0, 2)[bit]
    assert [c.chosen for c in steps] == [first, 2 - first]
    assert got.q[0].tolist() == [6, 0, 6, 0] and not got.q[1:].any()


def test_ties_change_the_run():
    """The same run with ``--ties lowest`` on the same hardware kind differs (the option is not ignored)."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(20, 12, epsilon_start=0.2, epsilon_min=0.2, seed=9, grid=grid)
    got, want, _ = check(grid, ties(cfg), 3)
    lowest, _ = learn_pipelined_amaranth(grid, cfg, lag=3)
    assert [r.steps for r in lowest.records] != [r.steps for r in got.records]


# --- random maps, tables, settings ----------------------------------------------------------------

@settings(max_examples=12, deadline=None)
@given(seed=st.integers(1, 2**32 - 1), rows=st.integers(1, 6), cols=st.integers(2, 6), lag=st.sampled_from([0, 3, 5]),
       n_actions=st.sampled_from([4, 8]), slippery=st.booleans(), alpha=st.integers(1, 65535),
       gamma=st.integers(0, 65535), max_steps=st.integers(1, 12), q_bits=st.integers(6, 16),
       walls=st.booleans(), spread=st.sampled_from([0, 1, 3]), eps=st.sampled_from([0.0, 0.3, 1.0]))
def test_random_runs(seed, rows, cols, lag, n_actions, slippery, alpha, gamma, max_steps, q_bits, walls, spread,
                     eps):
    """Random maps (with W or O), random tables of a few values (ties in most rows), random settings."""
    rng = np.random.default_rng(seed % 1000)
    grid = random_map(rows, cols, rng, 0.25, obstacle=Tile.W if walls else Tile.O)
    cfg = LearnConfig.make(10, max_steps, seed=seed, slippery=slippery, n_actions=n_actions, q_bits=q_bits,
                           grid=grid, epsilon_start=eps, epsilon_decay=0.8, epsilon_min=min(eps, 0.05))
    cfg = ties(LearnConfig(**{**cfg.as_dict(), "alpha_q": alpha, "gamma_q": gamma}))
    lo, hi = q_range(q_bits)
    if walls:                                                  # the walls form even without a W
        cfg = with_rewards(cfg, r_wall=cfg.r_step - 1 if cfg.r_step > lo else cfg.r_step + 1)
    q0 = rng.integers(-spread, spread + 1, size=(grid.n_states, n_actions)) * max(1, hi // 8)
    check(grid, cfg, lag, np.clip(q0, lo, hi))


def test_saturation_with_ties():
    """alpha = gamma = 1, W = 6 and a large negative R_W on a walled-in start: the entries clamp, and
    the flag is the model's in both modes."""
    grid = parse_map("WWW\nWSW\nWWW\nTTE")
    cfg = LearnConfig.make(20, 10, q_bits=6, q_frac=0, seed=3, grid=grid, alpha=1.0, gamma=1.0, n_actions=8)
    cfg = ties(with_rewards(cfg, r_goal=15, r_step=1, r_wall=-20))
    for lag in (0, 3, 5):
        got, _, _ = check(grid, cfg, lag)
        assert got.saturated


# --- Icarus, Verilator, the command line, the board -----------------------------------------------

def tie_case():
    """A random 5 x 6 map with an O, 8 actions, W = 10, a table of three values (many ties)."""
    rng = np.random.default_rng(12)
    grid = random_map(5, 6, rng, 0.2)
    cfg = ties(LearnConfig.make(40, 30, n_actions=8, q_bits=10, slippery=True, seed=21, grid=grid,
                                epsilon_decay=0.9))
    return grid, cfg, rng.integers(-1, 2, size=(grid.n_states, 8)) * 40


@pytest.fixture(scope="module")
def tie_runs():
    """The model's result and the amaranth driver's cycles of :func:`tie_case`, by lag."""
    grid, cfg, q0 = tie_case()
    out = {}
    for lag in (0, 3):
        got, cycles = learn_pipelined_amaranth(grid, cfg, q0, lag=lag)
        want = learn_lagged(grid, cfg, q0, lag)
        assert first_learn_difference(got, want) is None
        out[lag] = (want, cycles)
    return out


@pytest.mark.parametrize("lag", [0, 3])
def test_iverilog_random_ties(lag, tie_runs, tmp_path):
    grid, cfg, q0 = tie_case()
    got, cycles = learn_pipelined_iverilog(grid, cfg, q0, lag=lag, workdir=tmp_path)
    assert_same_run(got, cycles, tie_runs[lag])


@pytest.mark.parametrize("lag, load", [(0, False), (3, True)])
def test_verilator_random_ties(lag, load, tie_runs, tmp_path):
    """Inline memories, and the empty design with random ties and the images written through the ports."""
    grid, cfg, q0 = tie_case()
    got, cycles = learn_pipelined_verilator(grid, cfg, q0, lag=lag, load=load, cache=tmp_path / "cache")
    assert_same_run(got, cycles, tie_runs[lag])


@pytest.mark.parametrize("extra", [[], ["--lag", "5", "--map", "indoor11x11"]])
def test_cli_ties_random(extra, capsys):
    """``qaccel learn --learner pipelined --backend amaranth --ties random``: exit 0, the JSON's table,
    episodes and flag those of the model run of the same command."""
    argv = ["learn", "--map", "thesis4x4", "--episodes", "40", "--seed", "5", "--slippery", "--ties", "random",
            "--json", *extra]
    assert_cli_equals_model(argv, capsys)


def test_through_learn_on():
    """:func:`qaccel.runs.learning.learn_on` with ``learner="pipelined"`` equals the model (exact)."""
    grid = load_map("thesis4x4")
    cfg = ties(LearnConfig.make(30, 40, seed=6, slippery=True, grid=grid))
    got, _ = learn_on("amaranth", grid, cfg, learner="pipelined")
    want, _ = learn_on("model", grid, cfg)
    assert first_learn_difference(got, want) is None, first_learn_difference(got, want)


@pytest.mark.parametrize("backend", [BOARD, BOARD_WALLS])
def test_board_still_refuses_random_ties(backend):
    """The board's pipelined bitstreams are built without random ties: exit 2 naming the option; the
    simulation backends run it."""
    grid = load_map("thesis4x4")
    cfg = ties(LearnConfig.make(3, 10, grid=grid))
    with pytest.raises(UserError, match="--ties random"):
        check_learner("pipelined", grid, cfg, backend)
    for sim in ("amaranth", "iverilog", "verilator"):
        assert check_learner("pipelined", grid, cfg, sim) == "pipelined"
    assert check_learner("pipelined", grid, replace(cfg, ties="lowest"), backend) == "pipelined"
