# amaranth: UnusedElaboratable=no
"""Both inference tops and the learner with a memory code (docs/spec.md section 10), in amaranth.sim:
fault-free runs give the model's records with every count 0; words flipped from the simulator give
the hand-worked counts, marks and records; with ecc none the design has none of it."""

import numpy as np
import pytest
from amaranth.back import verilog
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware import TOPS, ActionSRAM, EnvSRAM
from gateware.learn.learner import QLearner
from gateware.learn.qtable_memory import QTableMemory
from qaccel import ecc as code
from qaccel.backends.amaranth.faults import flip_word, runs_amaranth
from qaccel.backends.base import Upset
from qaccel.backends.amaranth.learner import build as build_learner
from qaccel.backends.amaranth.learner import read_back, run_learner
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, parse_map, random_map
from qaccel.memmap import MemMap
from qaccel.pack import pack
from qaccel.record import Record
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import CLOCK_PERIOD, simulate_amaranth
from qaccel.tiles import Tile
from sw.learn import learn
from sw.model import run as model_run

from conftest import q_for_actions, random_q

ARCHS = ("thesis", "pipelined")
CODES = ("parity", "secded")


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 2 ** 32 - 1), st.sampled_from(ARCHS), st.sampled_from(CODES), st.sampled_from([4, 8]))
def test_fault_free_runs_equal_the_model_with_zero_counts(seed, arch, ecc, n_actions):
    rng = np.random.default_rng(seed)
    grid = random_map(int(rng.integers(1, 7)), int(rng.integers(2, 7)), rng)
    q = random_q(grid, n_actions, seed)
    run = RunConfig.make(12, 25, epsilon=int(rng.integers(0, 65536)), seed=int(rng.integers(1, 2 ** 32)),
                         slippery=bool(rng.integers(2)), arch=arch, ecc=ecc)
    status = {}
    records, _ = simulate_amaranth(pack(grid, q), grid.start, run, ready=0.6, status=status)
    assert records == model_run(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery)
    assert status == {"corrected": 0, "detected": 0, "error": 0}


# --- hand-worked upsets: thesis4x4, "right" everywhere --------------------------------------------
# From (0, 0) the agent goes right along row 0: (0,1), (0,2), (0,3), then bumps; every episode reads
# the policy word of (0, 1) once (its second step). Flipping the action's high bit there turns
# "right" (01) into "down" (11): the second step lands on the hole (1, 1).

GRID = load_map("thesis4x4")
Q_RIGHT = q_for_actions(GRID, 4, 1)
IMAGE = pack(GRID, Q_RIGHT)
ADDR_01 = IMAGE.memmap.address(0, 1)
ACTION_HIGH = 1 << (IMAGE.word_bits - 1)
EPISODES = 6
GOOD = [Record(i, Tile.T, 10, 0) for i in range(EPISODES)]          # truncated at (0, 3)
HOLE = [Record(i, Tile.O, 2, 0) for i in range(EPISODES)]


def one_upset(arch, ecc, memory, address, flips, cycle=0):
    run = RunConfig.make(EPISODES, 10, arch=arch, ecc=ecc)
    [(records, status)] = runs_amaranth(IMAGE, GRID.start, run, [Upset(1, cycle, memory, address, flips)])
    return records, status


@pytest.mark.parametrize("arch", ARCHS)
def test_secded_corrects_a_single_flip_at_every_use(arch):
    assert model_run(GRID, Q_RIGHT, EPISODES, 10) == GOOD
    records, status = one_upset(arch, "secded", "policy", ADDR_01, ACTION_HIGH)
    assert records == GOOD
    assert status == {"corrected": EPISODES, "detected": 0, "error": 0}      # one use per episode
    for bit in (0, 5, IMAGE.word_bits, IMAGE.word_bits + 5):                 # a value bit, check bits
        assert one_upset(arch, "secded", "policy", ADDR_01, 1 << bit)[1]["corrected"] == EPISODES


@pytest.mark.parametrize("arch", ARCHS)
def test_uncorrectable_words_are_used_as_read_and_mark_every_episode(arch):
    want = [Record(r.episode, r.last_tile, r.steps, r.reward, ecc_error=1) for r in HOLE]
    records, status = one_upset(arch, "parity", "policy", ADDR_01, ACTION_HIGH)
    assert records == want and status == {"corrected": 0, "detected": EPISODES, "error": 1}
    records, status = one_upset(arch, "secded", "policy", ADDR_01, ACTION_HIGH | 1)   # two flips
    assert records == want and status == {"corrected": 0, "detected": EPISODES, "error": 1}
    # Two flips in a parity word are not seen: the hole, silently.
    records, status = one_upset(arch, "parity", "policy", ADDR_01, ACTION_HIGH | 1)
    assert records == HOLE and status == {"corrected": 0, "detected": 0, "error": 0}


@pytest.mark.parametrize("arch", ARCHS)
def test_start_word_and_environment_word(arch):
    # The start word is used by the first step of every episode (on the pipelined top: latched once).
    start = IMAGE.memmap.address(0, 0)
    assert one_upset(arch, "secded", "policy", start, 1 << 3)[1]["corrected"] == EPISODES
    records, status = one_upset(arch, "parity", "policy", start, 1)
    assert status == {"corrected": 0, "detected": EPISODES, "error": 1} and all(r.ecc_error for r in records)
    # The goal-free row 0: make (0, 2) an obstacle (T 01 -> O 10 is two flips: uncorrectable in secded).
    env02 = IMAGE.memmap.address(0, 2)
    records, status = one_upset(arch, "secded", "env", env02, 0b11)
    assert [(r.last_tile, r.steps, r.ecc_error) for r in records] == [(Tile.O, 2, 1)] * EPISODES
    assert status["detected"] == EPISODES
    # A single flip there: corrected at the landing of every episode's second step.
    assert one_upset(arch, "secded", "env", env02, 0b01)[:2] == (GOOD, {"corrected": EPISODES, "detected": 0,
                                                                        "error": 0})


@pytest.mark.parametrize("arch", ARCHS)
def test_an_upset_mid_run_touches_only_the_episodes_after_it(arch):
    """Flipped in the cycle after episode 2's second step: episodes 0-2 are clean, 3-5 marked."""
    from qaccel.runconfig import RUN_LATENCY
    cycle = RUN_LATENCY[arch] - 1 + 2 * 10 + 2 + 1      # after the steps of episodes 0, 1 and two of 2
    records, status = one_upset(arch, "parity", "policy", ADDR_01, ACTION_HIGH, cycle)
    assert records[:3] == GOOD[:3]
    assert records[3:] == [Record(i, Tile.O, 2, 0, ecc_error=1) for i in range(3, EPISODES)]
    assert status == {"corrected": 0, "detected": 3, "error": 1}


@pytest.mark.parametrize("arch", ARCHS)
def test_ecc_none_has_no_status_and_no_mark(arch):
    """The default design: no ecc_* ports, the four record fields, Verilog free of the codec."""
    for dut in (TOPS[arch].from_image(IMAGE), TOPS[arch].from_image(IMAGE, ecc="none")):
        assert not [name for name in dut.signature.members if name.startswith("ecc")]
        assert set(dut.record_layout.members) == {"episode", "last_tile", "steps", "reward"}
    text = verilog.convert(TOPS[arch].from_image(IMAGE, trace=False), name="qaccel_top", emit_src=False)
    assert "ecc" not in text and "decoder" not in text and "encoder" not in text
    coded = verilog.convert(TOPS[arch].from_image(IMAGE, trace=False, ecc="secded"), name="qaccel_top",
                            emit_src=False)
    assert "output ecc_error" in coded and "decoder" in coded
    # ...and the flip, with no code, is a silent wrong run.
    records, status = one_upset(arch, "none", "policy", ADDR_01, ACTION_HIGH)
    assert records == HOLE and status == {"corrected": 0, "detected": 0, "error": 0}


@pytest.mark.parametrize("make", [
    lambda: EnvSRAM(3, 5, sync_read=True, ecc="secded"), lambda: ActionSRAM(4, 4, 8, 14, ecc="parity"),
    lambda: QTableMemory(3, 5, 4, 9, ecc="secded"), lambda: TOPS["pipelined"](5, 7, 8, 14, ecc="parity"),
    lambda: QLearner(4, 4, 4, 16, ecc="secded")], ids=["env", "policy", "q", "pipelined", "learner"])
def test_coded_blocks_convert_alone(make):
    """Port directions of the status members: a block converted alone (the simulator does not check them)."""
    dut = make()
    assert "ecc" in verilog.convert(dut, name="blk", emit_src=False)


def test_bad_mode_is_refused():
    with pytest.raises(Exception, match="ecc 'crc'"):
        TOPS["thesis"].from_image(IMAGE, ecc="crc")


# --- the learner ------------------------------------------------------------------------------------

def learn_with_upset(grid, cfg, memory, address, flips):
    """Learn ``cfg`` on the learner with ``flips`` XORed into stored word ``address`` of ``memory``
    (``env_sram``, ``q_memory``, ``policy_sram``) before the start; ``(LearnResult-like, status)``."""
    dut = build_learner(grid, cfg)
    out = {}

    async def bench(ctx):
        flip_word(ctx, dut.instances[memory].memory, address, flips)
        out["records"], _, _ = await run_learner(ctx, dut, grid, cfg)
        out["q"], out["policy"] = await read_back(ctx, dut, grid)
        out["status"] = {"corrected": ctx.get(dut.ecc_corrected), "detected": ctx.get(dut.ecc_detected),
                         "error": ctx.get(dut.ecc_error)}
    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    sim.add_testbench(bench)
    sim.run()
    return out


@pytest.mark.parametrize("entry_bit", [0, 15, 16, 21])
def test_learner_secded_corrects_a_flipped_q_entry(entry_bit):
    """A flip in the start row's entry of action 1 (a data or check bit): the row is read by the first
    step, corrected; the run equals the fixed-point model, table and policy included."""
    grid = parse_map("STT\nTOE")
    cfg = LearnConfig.make(40, 12, slippery=True, seed=3, ecc="secded")
    n = code.stored_bits("secded", cfg.q_bits)
    start = MemMap(grid.rows, grid.cols).address(*grid.start)
    out = learn_with_upset(grid, cfg, "q_memory", start, 1 << (n + entry_bit))
    want = learn(grid, cfg)
    assert out["records"] == want.records
    assert (out["q"] == want.q).all() and out["policy"] == want.policy
    assert out["status"]["corrected"] >= 1 and out["status"]["detected"] == 0 and out["status"]["error"] == 0


def test_learner_parity_flags_a_flipped_environment_word():
    grid = parse_map("STT\nTOE")
    cfg = LearnConfig.make(20, 12, seed=5, ecc="parity")
    goal = MemMap(grid.rows, grid.cols).address(1, 2)
    out = learn_with_upset(grid, cfg, "env_sram", goal, 1)            # E (11) reads as O (10), flagged
    want = learn(grid, cfg)
    reached = [r.episode for r in want.records if r.last_tile == Tile.E]
    assert reached, "the fault-free run reaches the goal"
    assert out["status"]["error"] == 1 and out["status"]["detected"] >= 1
    first = reached[0]
    assert out["records"][first].last_tile == Tile.O and out["records"][first].ecc_error == 1
    assert all(not r.ecc_error for r in out["records"][:first])
    assert [r.episode for r in out["records"]] == list(range(cfg.episodes))
