# amaranth: UnusedElaboratable=no
"""The eight-learner top's Q banks, eight memories (gateware/blocks/banks.py, docs/spec.md 9.7).

The claim the banks rest on: in any cycle of a job the ring's stages hold different learners, so the
two reads and the write of a cycle that a live learner needs name three different banks. A watcher
beside the top's own testbench (``learn_eight_amaranth``) checks it every cycle of whole jobs --
Q-learning and SARSA, exploring starts, a queue of runs (drains and clears), a starting table, a
stalling consumer -- while the runs are checked against the model as the other eight-learner tests
check them. A unit test checks the banks against a dictionary with the ring's kind of traffic.
"""

import numpy as np
import pytest
from amaranth.hdl import signed
from amaranth.lib import data
from amaranth.sim import Simulator

import qaccel.backends.amaranth.eight as eight_backend
from gateware.blocks.banks import Banks
from gateware.learn.eight import AGENTS
from qaccel.backends.amaranth.inference import CLOCK_PERIOD
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.maps import parse_map

from test_eight_learners import check
from test_eight_walls import check as check_with_draws


def watching(seen):
    """A stand-in for the backend's ``run_simulation`` that runs a watcher beside its testbench: every
    cycle of the job, each bank's accesses that a live learner needs (``rd_a`` for the learner in stage
    0, ``rd_b`` for stage 2, the write) go into ``seen`` as a list of banks; idle cycles are the host's."""

    def run_simulation(dut, testbench, vcd=None):
        sim = Simulator(dut)        # elaborates the top: its hooks are there from now on
        banks, stages, ab = dut.q_banks, dut.registers["stages"], dut.memmap.addr_bits

        async def watcher(ctx):
            sampled = ctx.tick().sample(dut.busy, stages[0]["live"], stages[2]["live"], banks.rd_a.en, banks.rd_a.addr,
                                        banks.rd_b.en, banks.rd_b.addr, banks.wr.en, banks.wr.addr)
            async for _, _, busy, live_a, live_b, en_a, addr_a, en_b, addr_b, wr_en, wr_addr in sampled:
                if busy:
                    seen.append([addr >> ab for on, addr in ((live_a & en_a, addr_a), (live_b & en_b, addr_b),
                                                             (wr_en != 0, wr_addr)) if on])

        sim.add_clock(CLOCK_PERIOD)
        sim.add_testbench(testbench)
        sim.add_testbench(watcher, background=True)
        sim.run()

    return run_simulation


#: (map, episodes, max steps, algorithm, starts, runs, a starting table, the consumer's ready). A starting
#: table only with eight runs: a queued run starts on a cleared bank (the model's runs each from the table).
CASES = {
    "q-queue-random-starts": ("STOT\nTTTT\nTOTE", 6, 9, "q", "random", 11, False, None),
    "sarsa-queue-random-starts": ("STOT\nTTTT\nTOTE", 6, 9, "sarsa", "random", 11, False, None),
    "sarsa-queue-fixed-start-stalls": ("STTO\nTOTE", 7, 6, "sarsa", "fixed", 10, False, 0.6),
    "q-eight-runs-table-random-starts": ("STOT\nTTTT\nTOTE", 5, 7, "q", "random", AGENTS, True, None),
    "sarsa-eight-runs-table-stalls": ("STTO\nTOTE", 6, 6, "sarsa", "fixed", AGENTS, True, 0.7),
}


@pytest.mark.parametrize("case", CASES)
def test_no_two_accesses_of_one_bank_in_a_cycle_and_runs_equal_the_model(case, monkeypatch):
    text, episodes, max_steps, algo, starts, runs, table, ready = CASES[case]
    grid = parse_map(text, random_starts=starts == "random")
    cfg = LearnConfig.make(episodes, max_steps, algo=algo, seed=13, slippery=True, grid=grid, starts=starts)
    q_init = None
    if table:       # every bank starts full, so a read served from the wrong bank or row shows
        lo, hi = q_range(cfg.q_bits)
        q_init = np.random.default_rng(3).integers(lo // 4, hi // 4, size=(grid.n_states, 4))
    seen = []
    monkeypatch.setattr(eight_backend, "run_simulation", watching(seen))
    # records, tables and flags equal the model's; with a consumer always ready, cycles and writes too
    # (a difference is reported after the watcher's finding, which would explain it)
    try:
        if starts == "random":
            check_with_draws(grid, cfg, runs=runs, q_init=q_init)
        else:
            check(grid, cfg, q_init, ready=ready, runs=runs)
        failed = None
    except AssertionError as exc:
        failed = exc
    assert seen, "the watcher saw no cycle"
    clashes = [(t, banks) for t, banks in enumerate(seen) if len(set(banks)) != len(banks)]
    assert not clashes, f"cycles (from the first busy one) with two accesses of one bank: {clashes[:5]}"
    if failed is not None:
        raise failed
    # not vacuous: many cycles with all three accesses, and those write every bank
    full = [b for b in seen if len(b) == 3]
    assert len(full) > len(seen) // 5 and {b[-1] for b in full} == set(range(AGENTS))


def test_banks_against_a_dictionary():
    """Random traffic of the ring's kind (two reads of different banks, both enabled or neither, a write
    of any row) against a dictionary: a read's data is the row at its address of the last enabled
    cycle, read before that cycle's write (read-first); an entry is written where its ``en`` bit is
    set. When the two reads name one bank, ``rd_a`` is served (the host's read while idle)."""
    ab, n, w = 2, 4, 6
    layout = data.ArrayLayout(signed(w), n)
    rng = np.random.default_rng(8)
    init = rng.integers(-32, 32, size=(8 << ab, n)).tolist()
    dut = Banks(ab, layout, init)
    failures = []

    async def bench(ctx):
        table = {addr: list(row) for addr, row in enumerate(init)}
        want = {"a": None, "b": None}
        for cycle in range(400):
            bank_a, bank_b = rng.choice(8, size=2, replace=cycle % 7 != 0)    # every 7th cycle: one bank
            ports = {"a": (dut.rd_a, int(bank_a)), "b": (dut.rd_b, int(bank_b))}
            en, addrs = int(rng.random() < 0.8), {}
            ens = {"a": en, "b": en}
            for name, (port, bank) in ports.items():
                addrs[name] = (bank << ab) | int(rng.integers(1 << ab))
                ctx.set(port.addr, addrs[name])
                ctx.set(port.en, ens[name])
            wr_addr, wr_en, wr_data = int(rng.integers(8 << ab)), int(rng.integers(1 << n)), rng.integers(-32, 32, n).tolist()
            ctx.set(dut.wr.addr, wr_addr)
            ctx.set(dut.wr.en, wr_en)
            ctx.set(dut.wr.data, wr_data)
            await ctx.tick()
            for name in ens:
                if ens[name] and not (name == "b" and bank_a == bank_b and ens["a"]):
                    want[name] = list(table[addrs[name]])
                elif ens[name]:
                    want[name] = None        # lost to rd_a: not checked until read again
            for i in range(n):
                if wr_en >> i & 1:
                    table[wr_addr][i] = wr_data[i]
            for name, (port, _) in ports.items():
                got = [int(v) for v in ctx.get(port.data)]
                if want[name] is not None and got != want[name]:
                    failures.append((cycle, name, got, want[name]))

    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    sim.add_testbench(bench)
    sim.run()
    assert not failures, failures[:5]
    assert len(dut.memories) == 8 and all(mem.depth == 1 << ab for mem in dut.memories)


def test_too_many_initial_rows_are_refused():
    with pytest.raises(ValueError, match="init rows for 8 banks of 4"):
        Banks(2, data.ArrayLayout(signed(4), 4), [[0] * 4] * 33)
