# amaranth: UnusedElaboratable=no
"""The host driver against the complete board design (UART, protocol engine, accelerator) in the
Amaranth simulator, bit by bit on the UART pins: records equal the reference model's, a slow host
loses nothing, and load times agree with the protocol's byte counts."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.link.board import BoardDesign
from qaccel.board import Board
from qaccel.board.protocol import UART_BITS_PER_BYTE, LinkFigures, Reply, write_payloads
from qaccel.board.sim_port import SimSerial
from qaccel.maps import load_map, random_map
from qaccel.pack import pack
from qaccel.record import decode
from qaccel.runconfig import RunConfig
from qaccel.runs.inference import run_model

from conftest import random_q

CLK, DIVISOR, TIMEOUT = 1_000_000, 4, 400
#: The accelerator's clock against the link's in the tests: slower, equal, faster, much faster
#: (none a ratio of small integers; on the iCEBreaker it is 62.25 MHz against 12).
CORE_RATIOS = (0.45, 1.0, 1.7, 4.3)


def board_for(image, divisor=DIVISOR, episode_bits=8, step_bits=8, arch="pipelined", agents=1, ratio=1.0,
              **port):
    mm = image.memmap
    design = BoardDesign(mm.rows, mm.cols, image.n_actions, image.value_bits, episode_bits=episode_bits,
                         step_bits=step_bits, clk_hz=CLK, divisor=divisor, timeout=TIMEOUT, arch=arch,
                         agents=agents, core_hz=round(CLK * ratio))
    sim = SimSerial(design, **port)
    return Board(sim, timeout=0.02), sim


@st.composite
def cases(draw):
    rows, cols = draw(st.sampled_from([(4, 4), (3, 5), (8, 8), (1, 6)]))
    n = draw(st.sampled_from([4, 8]))
    grid = random_map(rows, cols, np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1))))
    q = random_q(grid, n, draw(st.integers(0, 2 ** 32 - 1)))
    run = RunConfig.make(draw(st.integers(1, 7)), draw(st.integers(1, 30)),
                         draw(st.sampled_from([0, 65535, 20000])), draw(st.integers(1, 2 ** 32 - 1)),
                         draw(st.booleans()))
    return grid, q, run, draw(st.integers(2, 6)), draw(st.sampled_from(CORE_RATIOS))


@settings(max_examples=8, deadline=None)
@given(cases())
def test_records_equal_the_model(case):
    """Random maps, tables and runs, the accelerator's clock slower or faster than the link's."""
    grid, q, run, window, ratio = case
    image = pack(grid, q)
    board, sim = board_for(image, ratio=ratio)
    result = board.run(image, grid.start, run, window=window)
    want = run_model(grid, q, run)
    assert result.records == want
    steps = sum(r.steps for r in want)
    assert result.cycles >= steps + 2          # docs/spec.md 8.2, plus the cycles spent waiting for the link
    assert result.status.done and not result.status.busy and result.status.records == run.episodes
    assert sim.framing_errors == 0 and board.retried == 0


def test_two_runs_and_a_new_map_on_one_board():
    """Memories are rewritten through the write ports between runs (one bitstream, many maps)."""
    grid = load_map("thesis4x4")
    board, _ = board_for(pack(grid, random_q(grid, 4, 1)))
    for seed, g in ((1, grid), (2, random_map(4, 4, np.random.default_rng(9)))):
        q = random_q(g, 4, seed)
        run = RunConfig.make(5, 20, 30000, seed, True)
        assert board.run(pack(g, q), g.start, run, window=3).records == run_model(g, q, run)


def test_slow_host_loses_nothing_the_accelerator_waits():
    """A host that sleeps between records: with one credit at a time the accelerator waits for each
    (cycles far above steps + 2), and every record arrives, in order, equal to the model's."""
    grid = load_map("thesis4x4")
    q = random_q(grid, 4, 5)
    image = pack(grid, q)
    run = RunConfig.make(4, 15, 40000, 3, True)
    board, sim = board_for(image)
    board.load(image)
    board.configure(run, grid.start)
    board.start(0)                              # no credit yet
    started = sim.cycle
    for i in range(run.episodes):
        sim.run_for(0.001)                      # the host is busy elsewhere for 1 ms (1000 cycles)
        status = board.status()
        assert status.records == i and status.busy and status.credits == 0   # nothing sent without a credit
        assert not status.done                  # (not while a record waits, in the crossing or the engine)
        last_credit = sim.cycle
        board.credit(1)
        while len(board._records) < i + 1:      # the CREDIT reply comes first, then the record
            board._records.extend(f.payload for f in board._frames() if f.type == Reply.RECORD)
    got = [decode(int.from_bytes(p, "little"), 8, 8) for p in board._records]
    status = board.status()
    want = run_model(grid, q, run)
    assert got == want and status.done
    assert status.cycles > run.episodes * 1000 > sum(r.steps for r in want) + 2
    # the run is done when the last record is handed over, after the last CREDIT's frame has come
    # (the accelerator's clock is the link's here: cycles on the host's own count)
    assert status.cycles >= last_credit - started


def test_load_time_is_the_byte_count_at_the_baud_rate():
    """The simulated wire time of loading each memory equals the protocol's byte count x 10 bits x
    divisor cycles, plus at most a few bit times per frame (engine and host turn-around) and the
    clock crossing's wait per word (gateware/link/crossing.py: at most 5 link + 7 accelerator cycles,
    and two snapshots a frame)."""
    grid = random_map(8, 8, np.random.default_rng(3))
    for n, ratio in ((4, 1.0), (8, 0.45)):
        image = pack(grid, random_q(grid, n, n))
        board, sim = board_for(image, ratio=ratio)
        crossing = 5 + 7 / ratio
        info = board.info()                     # INFO (protocol 3): the link's clock and the accelerator's
        assert (info.clk_hz, info.core_hz) == (CLK, round(CLK * ratio))
        link = LinkFigures(CLK / DIVISOR, 3)
        for cmd, words, bits in ((0x02, image.env, 2), (0x03, image.policy, image.word_bits)):
            c0 = sim.cycle
            board.write_memory(cmd, words, bits)
            cycles = sim.cycle - c0
            out, back = link.load_bytes(len(words), bits)
            wire = (out + back) * UART_BITS_PER_BYTE * DIVISOR
            frames = len(write_payloads(words, bits))
            assert abs(link.load_seconds(len(words), bits) * CLK - wire) < 1e-6
            bound = wire + frames * (4 * 255 + 30 + 25 * DIVISOR + 2 * crossing) + len(words) * crossing
            assert wire <= cycles <= bound, (cycles, wire, bound)


@pytest.mark.parametrize("arch,agents", [("thesis", 1), ("pipelined", 2)])
def test_other_tops_behind_the_link_equal_the_model(arch, agents):
    """The thesis top and the two-agent top (docs/spec.md 4.3) behind the same link: INFO says the
    agents, and the records, agent 0's then agent 1's, equal the model's."""
    grid = random_map(4, 5, np.random.default_rng(21))
    q = random_q(grid, 4, 8)
    image = pack(grid, q)
    run = RunConfig.make(4, 25, 20000, 77, True, arch=arch, agents=agents)
    board, sim = board_for(image, arch=arch, agents=agents)
    assert board.info().agents == agents
    result = board.run(image, grid.start, run, window=3)
    assert result.records == run_model(grid, q, run)
    assert result.status.records == agents * run.episodes and sim.framing_errors == 0
