"""The eight-learner top with per-run settings (docs/spec.md section 9.7, "Per-run settings"): every
run of a job with its own alpha, gamma, epsilon schedule, seed, episodes and start rule is the
section 9 model run of its settings (sw.learn.learn, its seed as given), record for record, table
and flag, on amaranth, Icarus and Verilator; the cycles follow the ring's timing with each run's own
length; the host writes settings while idle; the backends pad short lists and split long ones."""

from dataclasses import replace

import numpy as np
import pytest
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.learn.eight import AGENTS, EightLearners
from gateware.learn.run_settings import settings_layout, settings_words
from qaccel.backends.amaranth.eight import job_config, learn_eight_amaranth, run_settings, start_run
from qaccel.backends.iverilog.eight import learn_eight_iverilog
from qaccel.backends.verilator.eight import learn_eight_verilator
from qaccel.learnconfig import MAX_RUNS, LearnConfig
from qaccel.maps import parse_map, random_map
from qaccel.memmap import MemMap
from qaccel.pack import env_words
from qaccel.rewards import Rewards
from qaccel.runs.compare import first_learn_difference
from qaccel.runs.eight import learn_settings_on, settings_jobs
from qaccel.tiles import Tile
from sw.learn import learn

from conftest import eight_bubbles, eight_schedule as schedule


def model_runs(grid, cfgs):
    """Independent expectation: each setting's single-learner model run (sw.learn.learn), nothing else."""
    return [learn(grid, c) for c in cfgs]


def same(got, want):
    assert len(got) == len(want)
    for j, (g, w) in enumerate(zip(got, want)):
        g = replace(g, records=[replace(r, agent=0) for r in g.records])
        diff = first_learn_difference(g, w)
        assert diff is None, f"run {j}: {diff}"


def passes(grid, cfg, steps):
    """A run's passes (steps and SARSA bubbles, fixed starts) from its model trace (conftest.eight_bubbles)."""
    trace = []
    learn(grid, cfg, trace=trace)
    return steps + eight_bubbles(grid, cfg, trace)


def varied(base, n, seed=0):
    """``n`` settings of ``base`` differing in every per-run field (fixed starts)."""
    rng = np.random.default_rng(seed)
    return [replace(base, alpha_q=int(rng.integers(1, 65536)), gamma_q=int(rng.integers(0, 65536)),
                    eps0=int(rng.integers(0, 65536)), eps_min=int(rng.integers(0, 65536)),
                    decay_q=int(rng.integers(0, 65536)), seed=int(rng.integers(1, 2 ** 32)),
                    episodes=int(rng.integers(1, base.episodes + 1))) for _ in range(n)]


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_runs_differing_in_every_setting_and_the_cycles(algo):
    """Ten runs (a queue: two wait) with different alpha, gamma, e0, e_min, decay, seed and episodes:
    each is the model run of its own settings, and the cycles are the ring's schedule of their passes."""
    grid = parse_map("STOT\nTTTT\nOTTE")
    base = LearnConfig.make(6, 9, algo=algo, slippery=True, grid=grid, rewards="warehouse")
    cfgs = varied(base, 10, 3)
    got, cycles = learn_eight_amaranth(grid, None, runs=10, settings=cfgs)
    want = model_runs(grid, cfgs)
    same(got, want)
    assert cycles == schedule([passes(grid, c, w.steps) for c, w in zip(cfgs, want)], grid.n_states, algo)[0]
    assert len({c.episodes for c in cfgs}) > 1 and len({w.q.tobytes() for w in want}) >= 8


def test_the_seed_is_used_as_given_and_a_setting_changes_only_its_run():
    """Eight copies of one run but for run 5's alpha: runs 0-4 and 6-7 are the same run (the same seed,
    no agent_seed), run 5 is the model run with its alpha and differs from them."""
    grid = parse_map("STT\nTOT\nTTE")
    base = LearnConfig.make(12, 12, seed=77, slippery=True, grid=grid, rewards="warehouse")
    cfgs = [base] * AGENTS
    cfgs[5] = replace(base, alpha_q=40000)
    got, _ = learn_eight_amaranth(grid, None, runs=AGENTS, settings=cfgs)
    same(got, model_runs(grid, cfgs))
    for j in (1, 2, 3, 4, 6, 7):
        assert np.array_equal(got[j].q, got[0].q) and got[j].records[-1].steps == got[0].records[-1].steps
    assert not np.array_equal(got[5].q, got[0].q)


def test_a_start_rule_per_run_on_a_wall_map():
    """Exploring starts for some runs, the fixed start for the others, on a map with walls and a wall
    reward: each run as its model run (docs/spec.md 11.1, 11.2)."""
    grid = parse_map("SWTT\nTWTO\nTTTE")
    base = LearnConfig.make(8, 10, grid=grid, rewards=Rewards(step=-1, obstacle=-10, goal=10, wall=-5), slippery=True)
    cfgs = [replace(c, starts="random" if j % 3 else "fixed") for j, c in enumerate(varied(base, 9, 5))]
    assert base.r_wall != base.r_step and {c.starts for c in cfgs} == {"random", "fixed"}
    got, _ = learn_eight_amaranth(grid, None, runs=9, settings=cfgs)
    same(got, model_runs(grid, cfgs))


@settings(max_examples=12, deadline=None)
@given(rows=st.integers(1, 3), cols=st.integers(2, 4), n=st.sampled_from([4, 8]), algo=st.sampled_from(["q", "sarsa"]),
       map_seed=st.integers(0, 2 ** 32 - 1), episodes=st.integers(1, 4), max_steps=st.integers(1, 8),
       runs=st.integers(AGENTS, 11), walls=st.booleans(), starts=st.lists(st.booleans(), min_size=11, max_size=11),
       seed=st.integers(0, 2 ** 32 - 1))
def test_random_jobs_with_per_run_settings_equal_the_model(rows, cols, n, algo, map_seed, episodes, max_steps, runs,
                                                          walls, starts, seed):
    grid = random_map(rows, cols, np.random.default_rng(map_seed), 0.3, obstacle=Tile.W if walls else Tile.O)
    if grid is None:
        return
    base = LearnConfig.make(episodes, max_steps, algo=algo, n_actions=n, slippery=True, grid=grid, rewards="warehouse")
    cfgs = [replace(c, starts="random" if s else "fixed") for c, s in zip(varied(base, runs, seed), starts)]
    got, _ = learn_eight_amaranth(grid, None, runs=runs, settings=cfgs)
    same(got, model_runs(grid, cfgs))


def test_host_writes_settings_while_idle_and_a_write_while_busy_is_dropped():
    """settings_wr replaces run 2's word before the job (its run is then the new settings' model run);
    a write during the job is dropped and flags wr_ignored."""
    grid = parse_map("ST\nTE")
    base = LearnConfig.make(3, 4, grid=grid, slippery=True, rewards="warehouse")
    cfgs = varied(base, AGENTS, 8)
    new = replace(cfgs[2], alpha_q=50000, seed=99, episodes=3)
    words = run_settings(grid, cfgs)
    cfg = job_config(cfgs)
    dut = EightLearners(2, 2, 4, cfg.q_bits, episode_bits=cfg.episode_bits, step_bits=cfg.step_bits,
                        env_init=env_words(grid), run_settings=words)
    new_word = run_settings(grid, [new])[0]
    seen, mm = {"records": []}, MemMap(2, 2)

    async def bench(ctx):
        ctx.set(dut.settings_wr.addr, 2)
        ctx.set(dut.settings_wr.data, new_word)
        ctx.set(dut.settings_wr.en, 1)
        await ctx.tick()
        ctx.set(dut.settings_wr.en, 0)
        seen["before"] = ctx.get(dut.wr_ignored)
        await start_run(ctx, dut, grid, cfg, settings=cfgs)
        ctx.set(dut.settings_wr.addr, 3)
        ctx.set(dut.settings_wr.data, new_word)
        ctx.set(dut.settings_wr.en, 1)
        await ctx.tick()
        ctx.set(dut.settings_wr.en, 0)
        seen["ignored"] = ctx.get(dut.wr_ignored)
        while not ctx.get(dut.done):
            await ctx.tick()
        for k in (2, 3):
            rows = []
            for a in range(2):
                for b in range(2):
                    ctx.set(dut.q_rd.addr, (k << mm.addr_bits) | mm.address(a, b))
                    await ctx.tick()
                    rows.append([int(v) for v in ctx.get(dut.q_rd.data)])
            seen[k] = np.array(rows)

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert seen["before"] == 0 and seen["ignored"] == 1
    assert np.array_equal(seen[2], learn(grid, new).q) and np.array_equal(seen[3], learn(grid, cfgs[3]).q)
    assert not np.array_equal(seen[2], learn(grid, cfgs[2]).q)


def test_short_lists_are_padded_and_long_ones_split():
    """settings_jobs: 3 settings -> one job of 8 (the last copied), 600 -> jobs of 255, 255, 90; and
    learn_settings_on gives exactly one result per setting, in order, on the model and amaranth."""
    grid = parse_map("STT\nTTE")
    base = LearnConfig.make(3, 6, grid=grid, slippery=True)
    cfgs = varied(base, 3, 11)
    jobs = settings_jobs(cfgs)
    assert [(f, len(c)) for f, c in jobs] == [(0, AGENTS)] and jobs[0][1][3:] == [cfgs[2]] * 5
    many = varied(base, 600, 12)
    assert [(f, len(c)) for f, c in settings_jobs(many)] == [(0, MAX_RUNS), (MAX_RUNS, MAX_RUNS), (510, 90)]
    got = learn_settings_on("amaranth", grid, cfgs)
    same(got, model_runs(grid, cfgs))
    assert [r.agent for r in got[2].records] == [2] * 3
    on_model = learn_settings_on("model", grid, many)
    assert len(on_model) == 600 and {r.agent for r in on_model[599].records} == {599}
    same(on_model[505:515], model_runs(grid, many[505:515]))


def test_runs_that_differ_in_a_shared_field_are_refused():
    grid = parse_map("ST\nTE")
    base = LearnConfig.make(3, 4, grid=grid)
    with pytest.raises(ValueError, match="max_steps"):
        job_config([base, replace(base, max_steps=5)])
    with pytest.raises(ValueError, match="settings"):
        learn_eight_amaranth(grid, None, runs=9, settings=[base] * 8)
    lay = settings_layout(1, 1, 2)
    assert "random_starts" not in lay.members
    with pytest.raises(ValueError, match="episodes 4 does not fit 2 bits"):
        settings_words([{**run_settings(grid, [base])[0], "episodes": 4}], lay)
    with pytest.raises(ValueError, match="seed and episodes must not be 0"):
        settings_words([{**run_settings(grid, [base])[0], "seed": 0}], lay)


@pytest.mark.parametrize("learn_on", [learn_eight_iverilog, learn_eight_verilator], ids=["iverilog", "verilator"])
def test_per_run_settings_in_verilog(learn_on, tmp_path):
    """The Verilog of the per-run settings design, under Icarus and Verilator: a queue of 10 runs, two
    with exploring starts, on a wall map, each equal to its model run."""
    grid = parse_map("SWTT\nTTTO\nTWTE")
    base = LearnConfig.make(7, 10, grid=grid, slippery=True, algo="sarsa", rewards="warehouse")
    cfgs = [replace(c, starts="random" if j in (2, 7) else "fixed") for j, c in enumerate(varied(base, 10, 21))]
    kw = {"cache": tmp_path / "cache"} if learn_on is learn_eight_verilator else {}
    got, cycles = learn_on(grid, None, runs=10, settings=cfgs, workdir=tmp_path / "w", **kw)
    same(got, model_runs(grid, cfgs))
    assert cycles == learn_eight_amaranth(grid, None, runs=10, settings=cfgs)[1]
