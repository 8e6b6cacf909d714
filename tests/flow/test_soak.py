"""Long runs and every counter's boundary on the Verilator backend (docs/spec.md section 10.5), against
the model: a 32,767-episode run (2^15 - 1, the largest a 15-bit episode counter holds; bench/soak.py
runs 1,048,575), episodes and step limits of 2^16 - 1 at 16-bit counters and one more with the
counters widened, the refusal of a count one over a given width, and the ECC use counters stopping
at 65535. No tool is skipped when missing (as in CI)."""

import numpy as np
import pytest

from qaccel.cli import main
from qaccel.errors import FieldError
from qaccel.backends.base import Upset
from qaccel.backends.verilator.faults import runs_verilator
from qaccel.maps import load_map, parse_map
from qaccel.pack import pack
from qaccel.qtable import from_gymnasium
from qaccel.record import Record
from qaccel.runconfig import RUN_LATENCY, RunConfig
from qaccel.backends.verilator.inference import simulate_verilator
from qaccel.thesis import FIG_3_9_GYM
from qaccel.tiles import Tile
from sw.model import run as model

from conftest import q_for_actions


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verilator-cache")


def check(grid, q, run, cache, **options):
    records, cycles = simulate_verilator(pack(grid, q), grid.start, run, cache=cache, **options)
    want = model(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery)
    assert records == want
    assert cycles == sum(r.steps for r in want) + RUN_LATENCY[run.arch]
    return records


@pytest.mark.parametrize("arch", ["thesis", "pipelined"])
def test_soak_32767_slippery_episodes(cache, arch):
    grid = load_map("thesis4x4")
    run = RunConfig.make(2 ** 15 - 1, 100, epsilon=3277, seed=2022, slippery=True, episode_bits=15, arch=arch)
    records = check(grid, from_gymnasium(FIG_3_9_GYM), run, cache)
    assert records[-1].episode == 2 ** 15 - 2
    assert {r.last_tile for r in records} >= {Tile.O, Tile.E}


# STE with "right" everywhere: every episode is 2 steps to the goal; T T / S ... bumping left: max_steps.
SHORT = parse_map("STE")
BUMP = parse_map("TT\nST\nTE")


@pytest.mark.parametrize("episodes,bits", [(2 ** 16 - 1, 16), (2 ** 16, None), (2 ** 16 + 1, 17)])
def test_episode_counter_boundary(cache, episodes, bits):
    run = RunConfig.make(episodes, 3, episode_bits=bits)
    assert run.episode_bits == (17 if bits is None else bits)
    records = check(SHORT, q_for_actions(SHORT, 4, 1), run, cache)
    assert [r.episode for r in records[-3:]] == [episodes - 3, episodes - 2, episodes - 1]
    assert set(records) >= {Record(episodes - 1, Tile.E, 2, 1)}


@pytest.mark.parametrize("arch", ["thesis", "pipelined"])
@pytest.mark.parametrize("max_steps,bits", [(2 ** 16 - 1, 16), (2 ** 16, None)])
def test_step_counter_boundary(cache, arch, max_steps, bits):
    run = RunConfig.make(3, max_steps, step_bits=bits, arch=arch)
    records = check(BUMP, q_for_actions(BUMP, 4, 0), run, cache)
    assert records == [Record(i, Tile.S, max_steps, 0) for i in range(3)]


def test_a_count_over_the_width_is_refused(tmp_path, capsys):
    with pytest.raises(FieldError, match="fits the 16-bit episode counter"):
        RunConfig.make(2 ** 16, 3, episode_bits=16)
    with pytest.raises(FieldError, match="fits the 16-bit step counter"):
        RunConfig.make(3, 2 ** 16, step_bits=16)
    np.save(tmp_path / "q.npy", from_gymnasium(FIG_3_9_GYM))
    assert main(["sim", "--map", "thesis4x4", "--qtable", str(tmp_path / "q.npy"), "--episodes", str(2 ** 16),
                 "--max-steps", "3", "--episode-bits", "16", "--backend", "verilator"]) == 2
    assert "--episodes 65536: expected a value that fits the 16-bit episode counter" in capsys.readouterr().err


# The ECC use counters: a bump at the start, forever; every step uses the start cell's policy word once.
SAT = parse_map("SE")
SAT_Q = q_for_actions(SAT, 4, 0)


@pytest.mark.parametrize("arch", ["thesis", "pipelined"])
@pytest.mark.parametrize("episodes,max_steps", [(2, 32767), (3, 21845), (4, 16384), (7, 10000)])
def test_ecc_counters_stop_at_65535(cache, arch, episodes, max_steps):
    uses = episodes * max_steps                      # 65534, 65535, 65536, 70000
    image = pack(SAT, SAT_Q)
    start = image.memmap.address(0, 0)
    for ecc, flips, key in (("secded", 1 << (image.word_bits + 2), "corrected"), ("parity", 1, "detected")):
        run = RunConfig.make(episodes, max_steps, step_bits=16, arch=arch, ecc=ecc)   # one build per design
        [(records, status)] = runs_verilator(image, SAT.start, run, [Upset(1, 0, "policy", start, flips)],
                                             cache=cache)[0]
        assert [(r.last_tile, r.steps) for r in records] == [(Tile.S, max_steps)] * episodes
        assert status[key] == min(uses, 65535)
        assert status["error"] == (key == "detected")
        assert all(r.ecc_error == (key == "detected") for r in records)
