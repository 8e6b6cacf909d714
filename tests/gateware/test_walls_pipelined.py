# amaranth: UnusedElaboratable=no
"""Walls and exploring starts (docs/spec.md sections 11.1, 11.2) on the pipelined top and the two-agent
top, against the software model (sw.model.run), record for record, step by step and cycle for cycle,
on hand-worked wall maps and on random ones."""

from dataclasses import astuple

import numpy as np
import pytest
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware import PipelinedAccelerator, TwoAgentAccelerator
from qaccel.maps import parse_map, random_map
from qaccel.maps.starts import exploring_start
from qaccel.pack import pack
from qaccel.prng import agent_seed, xorshift32
from qaccel.record import Record, decode
from qaccel.tiles import Tile
from sw.model import run as model_run

from conftest import q_for_actions, random_q

LEFT, RIGHT, UP, DOWN = range(4)          # the 4-action codes (docs/spec.md section 3)


def simulate(dut, start, episodes, max_steps, epsilon=0, seed=1, slippery=False, random_starts=False,
             ready=None, trace=None):
    """Run ``dut`` once from ``start`` (the fallback cell with ``random_starts``): ``(records, cycles)``.

    ``cycles`` counts from the cycle in which ``start`` is 1 (cycle 0) to the first with ``done``.
    ``ready``: None (always ready) or a list of bools repeated cyclically. ``trace``: a list that gets
    ``(episode, step, a, b, action, tile, chosen)`` per step from the trace port."""
    run = dict(start=start, episodes=episodes, max_steps=max_steps, epsilon=epsilon, seed=seed,
               slippery=slippery, random_starts=random_starts, ready=ready, trace=trace)
    return simulate_jobs(dut, [(None, run)])[0]


def simulate_jobs(dut, jobs):
    """Several runs in one simulation of ``dut``: ``jobs`` is a list of ``(image, run)``, ``run`` the
    keywords of :func:`simulate`; a job's ``image`` (if not None) is first written through the write
    ports. Returns a list of ``(records, cycles)``."""
    out = []

    async def bench(ctx):
        for image, run in jobs:
            if image is not None:
                await load(ctx, dut, image)
            out.append(await run_once(ctx, dut, **run))

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return out


async def load(ctx, dut, image):
    """Write ``image`` through ``env_wr`` and ``policy_wr``, a word of each per cycle."""
    for port, words in ((dut.env_wr, image.env), (dut.policy_wr, image.policy)):
        ctx.set(port.en, 1)
        for addr, word in enumerate(words):
            ctx.set(port.addr, addr)
            ctx.set(port.data, int(word))
            await ctx.tick()
        ctx.set(port.en, 0)


async def flip(ctx, dut, memory, address, bits):
    """XOR the stored (encoded) word ``address`` of the SRAM ``memory`` ("env_sram", "action_sram") with ``bits``."""
    row = dut.instances[memory].memory.data[address]
    ctx.set(row, ctx.get(row) ^ bits)


async def run_once(ctx, dut, start, episodes, max_steps, epsilon, seed, slippery, random_starts, ready, trace):
    """One run (see :func:`simulate`) from an idle ``dut``."""
    for name, value in (("episodes", episodes), ("max_steps", max_steps), ("start_a", start[0]),
                        ("start_b", start[1]), ("epsilon", epsilon), ("seed", seed), ("slippery", int(slippery))):
        ctx.set(getattr(dut, name), value)
    if dut.has_random_starts:
        ctx.set(dut.random_starts, int(random_starts))
    ctx.set(dut.results.ready, 1 if ready is None else int(ready[0]))
    ctx.set(dut.start, 1)
    await ctx.tick()
    ctx.set(dut.start, 0)
    records, cycle = [], 0
    while True:
        cycle += 1
        if ready is not None:
            ctx.set(dut.results.ready, int(ready[cycle % len(ready)]))
        if ctx.get(dut.done):
            return records, cycle
        if ctx.get(dut.results.valid) and ctx.get(dut.results.ready):
            records.append(decode(ctx.get(dut.results.payload.as_value()), dut.episode_bits, dut.step_bits,
                                  dut.AGENT_BITS, ecc=dut.ecc != "none"))
        if trace is not None and ctx.get(dut.trace.valid):
            tr = dut.trace
            trace.append(tuple(ctx.get(f) for f in (tr.episode, tr.step, tr.a, tr.b, tr.action, tr.tile, tr.chosen)))
        assert cycle < 40 * episodes * (max_steps + 17) + 64, "no done"
        await ctx.tick()


def draws_of(grid, seed, records):
    """The start draws the model makes in a run whose episodes took ``records``' steps (section 11.2)."""
    x, total = seed, 0
    for r in records:
        x, _, draws = exploring_start(x, grid)
        total += draws
        for _ in range(r.steps):
            x = xorshift32(x)
    return total


def starts_of(random_starts, grid):
    """The cell on ``start_a``/``start_b``: the map's start, or with exploring starts the fallback."""
    return grid.first_free() if random_starts else grid.start


def check_one(grid, q, episodes, max_steps, epsilon=0, seed=1, slippery=False, starts="fixed", ready=None,
              trace=True):
    """The pipelined top against the model: records, trace and ``cycles`` (steps + 5 + draws)."""
    rs = starts == "random"
    dut = PipelinedAccelerator.from_image(pack(grid, q), trace=trace, random_starts=rs)
    got_trace = [] if trace else None
    records, cycles = simulate(dut, starts_of(rs, grid), episodes, max_steps, epsilon, seed, slippery, rs,
                               ready=ready, trace=got_trace)
    want_trace = []
    want = model_run(grid, q, episodes, max_steps, epsilon, seed, slippery, trace=want_trace, starts=starts)
    assert records == want
    if trace:
        assert got_trace == [astuple(t) for t in want_trace]
    least = sum(r.steps for r in want) + 5 + (draws_of(grid, seed, want) if rs else 0)
    assert cycles == least if ready is None else cycles >= least
    return records, cycles


def check_two(grid, q, episodes, max_steps, epsilon=0, seed=1, slippery=False, starts="fixed", ready=None):
    """The two-agent top against two model runs (agent k seeded agent_seed(seed, k)) and section 4.3's
    cycles with each agent's draws counted as steps: max(2 (N0 + D0) + 9, 2 (N1 + D1) + 10)."""
    rs = starts == "random"
    dut = TwoAgentAccelerator.from_image(pack(grid, q), trace=False, random_starts=rs)
    records, cycles = simulate(dut, starts_of(rs, grid), episodes, max_steps, epsilon, seed, slippery, rs,
                               ready=ready)
    want, n = [], []
    for agent in (0, 1):
        mine = model_run(grid, q, episodes, max_steps, epsilon, agent_seed(seed, agent), slippery, starts=starts)
        want.append([Record(r.episode, r.last_tile, r.steps, r.reward, agent) for r in mine])
        n.append(sum(r.steps for r in mine) + (draws_of(grid, agent_seed(seed, agent), mine) if rs else 0))
    assert [r for r in records if r.agent == 0] == want[0]
    assert [r for r in records if r.agent == 1] == want[1]
    least = max(2 * n[0] + 9, 2 * n[1] + 10)
    assert cycles == least if ready is None else cycles >= least
    return records, cycles


def both(grid, q, episodes, max_steps, **kw):
    """check_one and check_two on the same run; the pipelined top's records."""
    check_two(grid, q, episodes, max_steps, **kw)
    return check_one(grid, q, episodes, max_steps, **kw)[0]


# --- hand-worked wall maps ----------------------------------------------------------------------------

def test_corridor_between_walls():
    """A corridor: right reaches E in 4 steps; up and down hit a wall at once and stay on S."""
    grid = parse_map("WWWWW\nSTTTE\nWWWWW")
    assert both(grid, q_for_actions(grid, 4, RIGHT), 2, 10) == [Record.of(i, Tile.E, 4) for i in range(2)]
    assert both(grid, q_for_actions(grid, 4, UP), 2, 7) == [Record.of(i, Tile.S, 7) for i in range(2)]
    assert both(grid, q_for_actions(grid, 4, DOWN), 1, 1) == [Record.of(0, Tile.S, 1)]


def test_goal_behind_a_wall():
    """Right from S: one step to T, then the wall in front of E blocks every step (truncated on T);
    the way around (down, right, right, right, up) reaches E in 5 steps."""
    grid = parse_map("STWE\nTTTT")
    assert both(grid, q_for_actions(grid, 4, RIGHT), 3, 6) == [Record.of(i, Tile.T, 6) for i in range(3)]
    around = [DOWN, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, RIGHT, UP]     # by state, row by row
    assert both(grid, q_for_actions(grid, 4, around), 2, 9) == [Record.of(i, Tile.E, 5) for i in range(2)]


def test_dead_end():
    """A corridor into a dead end: right walks to its last cell and is blocked there (truncated on T);
    left from S is a bump at the grid's edge, the same event."""
    grid = parse_map("STTW\nWWWE")
    assert both(grid, q_for_actions(grid, 4, RIGHT), 2, 8) == [Record.of(i, Tile.T, 8) for i in range(2)]
    assert both(grid, q_for_actions(grid, 4, LEFT), 1, 3) == [Record.of(0, Tile.S, 3)]


def test_diagonal_between_two_walls():
    """8 actions: down-right passes between the walls at (0, 1) and (1, 0) -- only the target decides;
    down is blocked by the wall below; up-left is a bump."""
    grid = parse_map("SW\nWE")
    assert both(grid, q_for_actions(grid, 8, 5), 2, 4) == [Record.of(i, Tile.E, 1) for i in range(2)]
    assert both(grid, q_for_actions(grid, 8, 6), 1, 4) == [Record.of(0, Tile.S, 4)]
    assert both(grid, q_for_actions(grid, 8, 1), 1, 2) == [Record.of(0, Tile.S, 2)]


def test_obstacle_and_wall_and_slip():
    """O still ends an episode on a wall map; epsilon and the slip draw from the same PRNG."""
    grid = parse_map("STWTT\nTWOTE\nTTTTW")
    both(grid, random_q(grid, 4, 8), 6, 30, epsilon=30000, seed=99, slippery=True)
    both(grid, random_q(grid, 8, 9), 6, 30, epsilon=30000, seed=5, slippery=True)


# --- exploring starts ---------------------------------------------------------------------------------

def test_random_starts_on_a_wall_map():
    grid = parse_map("STWTT\nTWOTE\nTTTTW")
    for seed in (1, 12345, 2 ** 32 - 1):
        both(grid, q_for_actions(grid, 4, RIGHT), 8, 12, seed=seed, starts="random")
    both(grid, random_q(grid, 8, 2), 8, 20, epsilon=20000, seed=3, slippery=True, starts="random")


def test_random_starts_fall_back_after_16_draws():
    """Three free cells in 64: about half the episodes draw 16 cells that are not free and start from
    the fallback (7, 4), where left is blocked for good; from (7, 6) or (7, 7) left reaches E. With
    epsilon and the slip, the fallback's first step takes the draw after the 16th."""
    grid = parse_map("\n".join(["WWWWWWWW"] * 7 + ["WWWWTETT"]), random_starts=True)
    q = q_for_actions(grid, 4, LEFT)
    records = both(grid, q, 8, 6, starts="random")
    x, fallbacks = 1, 0
    for r in records:
        x, cell, draws = exploring_start(x, grid)
        fallbacks += draws == 16
        assert (r.last_tile, r.steps) == ((Tile.T, 6) if cell == (7, 4) else (Tile.E, 1 if cell == (7, 6) else 2))
        for _ in range(r.steps):
            x = xorshift32(x)
    assert 2 <= fallbacks <= 6           # both kinds of start are exercised
    both(grid, random_q(grid, 4, 1), 8, 6, epsilon=30000, seed=4, slippery=True, starts="random")


def test_random_starts_without_walls_and_without_prng_blocks():
    """A map without W (2-bit tiles) and a design without epsilon/slip: the PRNG is there for the draws."""
    grid = parse_map("STTO\nTOTT\nTTTE")
    q = random_q(grid, 4, 4)
    dut = PipelinedAccelerator.from_image(pack(grid, q), dynamic=False, random_starts=True, trace=False)
    records, cycles = simulate(dut, grid.first_free(), 7, 15, random_starts=True)
    want = model_run(grid, q, 7, 15, starts="random")
    assert records == want
    assert cycles == sum(r.steps for r in want) + 5 + draws_of(grid, 1, want)
    both(grid, q, 7, 15, starts="random", seed=77)


def test_random_starts_input_low_is_a_fixed_run():
    """A design with exploring starts, run with its input random_starts at 0: section 4's run, with
    section 4's cycles."""
    grid = parse_map("STWTT\nTWOTE\nTTTTW")
    q = random_q(grid, 4, 6)
    want = [model_run(grid, q, 5, 20, 30000, agent_seed(9, k), True) for k in (0, 1)]
    n = [sum(r.steps for r in w) for w in want]
    for top, least in ((PipelinedAccelerator, n[0] + 5), (TwoAgentAccelerator, max(2 * n[0] + 9, 2 * n[1] + 10))):
        dut = top.from_image(pack(grid, q), trace=False, random_starts=True)
        records, cycles = simulate(dut, grid.start, 5, 20, 30000, 9, True, random_starts=False)
        for k in range(dut.AGENT_BITS + 1):
            assert [(r.episode, r.last_tile, r.steps) for r in records if r.agent == k] == \
                [(r.episode, r.last_tile, r.steps) for r in want[k]]
        assert cycles == least


# --- random wall maps against the model ---------------------------------------------------------------

@st.composite
def wall_cases(draw, sizes=((4, 4), (5, 7), (1, 7), (7, 1), (3, 3), (8, 8), (2, 9))):
    """A random map with walls (and now and then an O), a table, a run and how its starts are chosen."""
    rows, cols = draw(st.sampled_from(sizes))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    grid = random_map(rows, cols, rng, obstacle_density=draw(st.sampled_from([0.15, 0.3, 0.5])), obstacle=Tile.W)
    if draw(st.booleans()):           # a few O among the free cells (never the start)
        tiles = grid.tiles.copy()
        tiles[(tiles == Tile.T) & (rng.random(tiles.shape) < 0.15)] = Tile.O
        grid = type(grid)(tiles, grid.start, grid.name)
    n = draw(st.sampled_from([4, 8]))
    q = (q_for_actions(grid, n, draw(st.integers(0, n - 1))) if draw(st.integers(0, 3)) == 0
         else random_q(grid, n, draw(st.integers(0, 2 ** 32 - 1))))
    run = dict(episodes=draw(st.integers(1, 5)), max_steps=draw(st.integers(1, 40)),
               epsilon=draw(st.sampled_from([0, 65535, 20000])), seed=draw(st.integers(1, 2 ** 32 - 1)),
               slippery=draw(st.booleans()), starts=draw(st.sampled_from(["fixed", "random"])))
    return grid, q, run


@settings(max_examples=30, deadline=None)
@given(wall_cases())
def test_pipelined_random_wall_maps_equal_model(case):
    grid, q, run = case
    check_one(grid, q, **run)


@settings(max_examples=15, deadline=None)
@given(wall_cases())
def test_two_agent_random_wall_maps_equal_model(case):
    grid, q, run = case
    check_two(grid, q, **run)


@settings(max_examples=8, deadline=None)
@given(wall_cases(sizes=((4, 4), (3, 5))), st.lists(st.booleans(), min_size=1, max_size=7))
def test_stalls_on_wall_maps(case, ready):
    """A consumer that is not always ready: nothing lost, repeated or reordered, draws included."""
    grid, q, run = case
    ready = ready + [True]
    check_one(grid, q, ready=ready, **run)
    check_two(grid, q, ready=ready, **run)


# --- the design: ports, write ports, memory codes ------------------------------------------------------

@pytest.mark.parametrize("top", [PipelinedAccelerator, TwoAgentAccelerator])
def test_ports_of_the_options(top):
    """3-bit env_wr words with walls; the input random_starts only with exploring starts."""
    walls = pack(parse_map("STW\nTTE"), random_q(parse_map("STW\nTTE"), 4, 1))
    plain = pack(parse_map("STO\nTTE"), random_q(parse_map("STO\nTTE"), 4, 1))
    assert walls.tile_bits == 3 and plain.tile_bits == 2
    for image, rs in ((walls, False), (walls, True), (plain, False), (plain, True)):
        dut = top.from_image(image, trace=False, random_starts=rs)
        assert len(dut.env_wr.data) == image.tile_bits
        members = dut.signature.members
        assert ("random_starts" in members) == rs


@pytest.mark.parametrize("top", [PipelinedAccelerator, TwoAgentAccelerator])
def test_wall_maps_loaded_through_the_write_ports(top):
    """One design, three wall maps written through the 3-bit write port between runs, fixed and
    exploring starts in turn: each run equals the model on the map it was given."""
    rng = np.random.default_rng(5)
    grids = [random_map(4, 5, rng, obstacle_density=0.4, obstacle=Tile.W) for _ in range(3)]
    qs = [random_q(g, 4, i) for i, g in enumerate(grids)]
    dut = top.from_image(pack(grids[0], qs[0]), trace=False, random_starts=True)
    jobs, wants = [], []
    for i, (grid, q) in enumerate(zip(grids, qs)):
        assert grid.has_walls
        starts = ("random", "fixed")[i % 2]
        run = dict(start=starts_of(starts == "random", grid), episodes=4, max_steps=25, epsilon=15000, seed=3 + i,
                   slippery=True, random_starts=starts == "random", ready=None, trace=None)
        jobs.append((pack(grid, q) if i else None, run))
        wants.append([model_run(grid, q, 4, 25, 15000, agent_seed(3 + i, k), True, starts=starts) for k in (0, 1)])
    for (records, _), want in zip(simulate_jobs(dut, jobs), wants):
        for k in range(dut.AGENT_BITS + 1):
            assert [(r.episode, r.last_tile, r.steps) for r in records if r.agent == k] == \
                [(r.episode, r.last_tile, r.steps) for r in want[k]]


@pytest.mark.parametrize("ecc", ["parity", "secded"])
def test_pipelined_memory_code_with_walls_and_exploring_starts(ecc):
    """With a memory code and no fault: the model's records, no error mark, no use counted bad."""
    grid = parse_map("STWTT\nTWOTE\nTTTTW")
    q = random_q(grid, 4, 3)
    for starts in ("fixed", "random"):
        rs = starts == "random"
        dut = PipelinedAccelerator.from_image(pack(grid, q), trace=False, ecc=ecc, random_starts=rs)
        records, _ = simulate(dut, starts_of(rs, grid), 6, 20, 20000, 7, True, rs)
        assert records == model_run(grid, q, 6, 20, 20000, 7, True, starts=starts)


def test_pipelined_corrected_words_on_a_wall_map():
    """SECDED, one bit flipped in the wall word beside the start and one in the start cell's policy
    word: the model's records (S pushes into the wall: blocked for good), and every use counted as
    corrected -- 2 x 5 steps each read the wall word and use the start's policy word -- none bad."""
    grid = parse_map("SWT\nTTE")
    q = q_for_actions(grid, 4, RIGHT)
    dut = PipelinedAccelerator.from_image(pack(grid, q), trace=False, ecc="secded")
    out = {}

    async def bench(ctx):
        await flip(ctx, dut, "env_sram", dut.memmap.address(0, 1), 0b10)
        await flip(ctx, dut, "action_sram", dut.memmap.address(0, 0), 0b1)
        out["records"], _ = await run_once(ctx, dut, grid.start, 2, 5, 0, 1, False, False, None, None)
        out["status"] = [ctx.get(p) for p in (dut.ecc_error, dut.ecc_corrected, dut.ecc_detected)]

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert out["records"] == model_run(grid, q, 2, 5) == [Record.of(i, Tile.S, 5) for i in range(2)]
    assert out["status"] == [0, 20, 0]
