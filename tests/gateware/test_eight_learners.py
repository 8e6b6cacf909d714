"""The eight-learner top (gateware/learn/eight.py) against runs of the fixed-point model
(docs/spec.md section 9.7).

Every job compares each run's records, final Q table (from the ``tables`` stream) and saturation
flag with the model run of its seed, the sequence of Q writes of each learner (watched on the
memory's write port) with the model's updates of the runs it took, in order, and the cycle count
with the schedule the spec defines (``conftest.eight_schedule``; with eight runs, cycles = max_k (8 N_k + k)
+ 4 for Q-learning). The hazard cases of the one learner are named here too: for this top they
are not hazards (a learner's update is written before its next read), and these tests show it
computes them exactly.
"""

from dataclasses import replace

import numpy as np
import pytest
from amaranth.sim import Simulator
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.learn.eight import AGENTS, RUN_BITS, EightLearners
from qaccel.cli import main
from qaccel.backends.amaranth.eight import build, learn_eight_amaranth, start_run
from qaccel.learnconfig import LearnConfig, q_range
from qaccel.runs.learning import first_learn_difference
from qaccel.maps import load_map, parse_map, random_map
from qaccel.memmap import MemMap
from qaccel.prng import AGENT_SEED_XOR, agent_seed
from qaccel.record import decode
from sw.learn import learn, learn_eight

from conftest import eight_bubbles, eight_schedule as schedule


def watch_writes(grid, cfg, q_init=None, runs=AGENTS):
    """Run the top in amaranth.sim with always-ready consumers; return (the writes of each learner's
    bank as (state, action, value) lists, with a drain's clearing of a row as (state, None, 0),
    records, cycles)."""
    dut = build(grid, cfg, q_init)
    mm = MemMap(grid.rows, grid.cols)
    state = {mm.address(a, b): grid.state(a, b) for a in range(grid.rows) for b in range(grid.cols)}
    out = {"writes": [[] for _ in range(AGENTS)], "records": []}
    every = (1 << cfg.n_actions) - 1

    async def bench(ctx):
        await start_run(ctx, dut, grid, cfg, runs=runs)
        wr = dut.q_write
        cycle = 0
        while True:
            cycle += 1
            en, addr, data, done, valid, payload = (ctx.get(wr.en), ctx.get(wr.addr), ctx.get(wr.data), ctx.get(dut.done),
                                                    ctx.get(dut.results.valid), ctx.get(dut.results.payload.as_value()))
            if done:
                break
            if valid:
                out["records"].append(decode(payload, dut.episode_bits, dut.step_bits, RUN_BITS))
            k, cell = addr >> mm.addr_bits, addr & (mm.depth - 1)
            if en == every and all(int(v) == 0 for v in data):
                out["writes"][k].append((state[cell], None, 0))
            else:
                for c in range(cfg.n_actions):
                    if en >> c & 1:
                        out["writes"][k].append((state[cell], c, int(data[c])))
            await ctx.tick()
        out["cycles"] = cycle

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    return out["writes"], out["records"], out["cycles"]


def check(grid, cfg, q_init=None, ready=None, runs=AGENTS):
    """The top against ``runs`` model runs in every respect; returns (results, cycles, bubbles per run)."""
    want = learn_eight(grid, cfg, AGENTS, q_init, runs=runs)
    got, cycles = learn_eight_amaranth(grid, cfg, q_init, ready=ready, runs=runs)
    assert len(got) == runs
    for k in range(runs):
        diff = first_learn_difference(got[k], want[k])
        assert diff is None, f"run {k}: {diff}"
    traces = []
    for k in range(runs):
        traces.append([])
        learn(grid, replace(cfg, seed=agent_seed(cfg.seed, k)), q_init, trace=traces[-1])
    bub = [eight_bubbles(grid, cfg, t) for t in traces]
    if ready is None:
        expected, taken = schedule([w.steps + b for w, b in zip(want, bub)], grid.n_states, cfg.algo)
        assert cycles == expected
        writes, _, _ = watch_writes(grid, cfg, q_init, runs)
        for k in range(AGENTS):
            seq = []
            for i, j in enumerate(taken[k]):
                seq += [u for t in traces[j] for u in t.updates]
                if i + 1 < len(taken[k]):   # the drain before the next run clears the bank
                    seq += [(grid.state(a, b), None, 0) for a in range(grid.rows) for b in range(grid.cols)]
            assert writes[k] == seq, f"learner {k}: write sequence"
    return got, cycles, bub


def fixed(cfg, x):
    return int(round(x * 2 ** cfg.q_frac))


def test_seeds_of_the_learners():
    """docs/spec.md section 9.7: seed, then seed ^ (k * 0x9E3779B9 mod 2^32), or that multiple if 0."""
    assert [agent_seed(1, k) for k in range(3)] == [1, 1 ^ AGENT_SEED_XOR, 1 ^ ((2 * AGENT_SEED_XOR) & 0xFFFFFFFF)]
    k3 = (3 * AGENT_SEED_XOR) & 0xFFFFFFFF
    assert agent_seed(k3, 3) == k3                     # the XOR is 0: the multiple itself
    grid = parse_map("STE")                            # and the hardware seeds learner 3 with it too
    check(grid, LearnConfig.make(3, 6, seed=k3, slippery=True, grid=grid))


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_bump_on_every_step(algo):
    """The one learner's worst hazard (each choice depends on the update of the step before, in the
    same row): here each learner's next pass reads its row after the write."""
    grid = parse_map("SO\nOE")
    cfg = LearnConfig.make(3, 40, algo=algo, epsilon_start=0, epsilon_min=0, seed=5, grid=grid)
    cfg = LearnConfig(**{**cfg.as_dict(), "r_step": -fixed(cfg, 0.25)})
    q0 = np.zeros((grid.n_states, 4), dtype=np.int64)
    q0[0] = [fixed(cfg, 1.0), -fixed(cfg, 1.0), fixed(cfg, 1.0), -fixed(cfg, 1.0)]
    check(grid, cfg, q0)


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_corridor_start_next_to_goal_and_step_limit_of_one(algo):
    grid = parse_map("STTTTE")
    check(grid, LearnConfig.make(20, 20, algo=algo, epsilon_decay=0.9, seed=11, grid=grid))
    for text in ("SE", "OSE", "S\nE"):
        grid = parse_map(text)
        _, _, bub = check(grid, LearnConfig.make(12, 7, algo=algo, seed=3, slippery=True, grid=grid))
        assert algo == "q" or max(bub) > 1       # SARSA: end-of-episode updates on the start row
    grid = load_map("thesis4x4")
    got, _, _ = check(grid, LearnConfig.make(15, 1, algo=algo, seed=9, slippery=True))
    assert all(r.steps == 1 for res in got for r in res.records)


def test_sarsa_across_episode_ends():
    """Many short episodes on a map full of holes: each learner's owed updates cross every episode end."""
    grid = parse_map("STOT\nTOTT\nTTTO\nOTTE")
    for seed in (1, 2):
        check(grid, LearnConfig.make(25, 12, algo="sarsa", seed=seed, slippery=True, grid=grid))


def test_stalling_consumer_changes_nothing_but_time():
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(12, 30, seed=4, slippery=True)
    _, free, _ = check(grid, cfg)
    _, stalled, _ = check(grid, cfg, ready=0.3)
    assert stalled > free


def test_saturation_is_reported_per_learner():
    grid = parse_map("STE")
    cfg = LearnConfig(episodes=20, max_steps=9, q_bits=4, q_frac=0, r_goal=7, r_step=-8, r_obstacle=0,
                      alpha_q=65535, gamma_q=65535, seed=3, slippery=True)
    got, _, _ = check(grid, cfg)
    assert any(r.saturated for r in got)
    cfg = replace(cfg, episodes=2, max_steps=5)   # in a queue each flag comes with its drained table
    got, _, _ = check(grid, cfg, runs=12)
    flags = [r.saturated for r in got]
    assert any(flags[8:]) and not all(flags[8:]) and any(flags[:8]) and not all(flags[:8])


def test_eight_actions_and_a_starting_table():
    rng = np.random.default_rng(5)
    grid = random_map(4, 5, rng, 0.2)
    cfg = LearnConfig.make(10, 15, seed=7, slippery=True, n_actions=8, grid=grid, rewards="warehouse")
    lo, hi = q_range(cfg.q_bits)
    check(grid, cfg, rng.integers(lo // 4, hi // 4, size=(grid.n_states, 8)))


def test_host_ports_write_and_read_banks_and_drop_writes_while_busy():
    """q_wr writes a row of one bank while idle (read back a cycle later); a write while busy is
    dropped and flags wr_ignored; the next run starts from the tables the banks hold."""
    grid = parse_map("ST\nTE")
    cfg = LearnConfig.make(2, 4, seed=6, grid=grid)
    dut = EightLearners(2, 2, 4, cfg.q_bits, episode_bits=cfg.episode_bits, step_bits=cfg.step_bits,
                             env_init=[1, 0, 0, 3])
    mm = MemMap(2, 2)
    seen = {}

    async def bench(ctx):
        ctx.set(dut.q_wr.addr, (5 << mm.addr_bits) | 3)
        ctx.set(dut.q_wr.data, [1, -2, 3, -4])
        ctx.set(dut.q_wr.en, 1)
        await ctx.tick()
        ctx.set(dut.q_wr.en, 0)
        ctx.set(dut.q_rd.addr, (5 << mm.addr_bits) | 3)
        await ctx.tick()
        seen["row"] = [int(v) for v in ctx.get(dut.q_rd.data)]
        await start_run(ctx, dut, grid, cfg)
        ctx.set(dut.q_wr.addr, 0)
        ctx.set(dut.q_wr.data, [7, 7, 7, 7])
        ctx.set(dut.q_wr.en, 1)
        await ctx.tick()
        ctx.set(dut.q_wr.en, 0)
        seen["ignored"] = ctx.get(dut.wr_ignored)
        while not ctx.get(dut.done):
            await ctx.tick()
        ctx.set(dut.q_rd.addr, 0)
        await ctx.tick()
        seen["row0"] = [int(v) for v in ctx.get(dut.q_rd.data)]

    sim = Simulator(dut)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert seen["row"] == [1, -2, 3, -4] and seen["ignored"] == 1 and seen["row0"] != [7, 7, 7, 7]


@settings(max_examples=30, deadline=None)
@given(rows=st.integers(1, 4), cols=st.integers(1, 4), n=st.sampled_from([4, 8]), slippery=st.booleans(),
       algo=st.sampled_from(["q", "sarsa"]),
       map_seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 5), max_steps=st.integers(1, 12),
       q_bits=st.integers(3, 16), alpha=st.integers(1, 65535), gamma=st.integers(0, 65535),
       eps0=st.integers(0, 65535), eps_min=st.integers(0, 65535), decay=st.integers(0, 65535),
       seed=st.integers(1, 2**32 - 1), with_init=st.booleans(), data=st.data())
def test_random_runs_equal_eight_model_runs(rows, cols, n, slippery, algo, map_seed, episodes, max_steps, q_bits, alpha,
                                            gamma, eps0, eps_min, decay, seed, with_init, data):
    if rows * cols < 2:
        return
    rng = np.random.default_rng(map_seed)
    grid = random_map(rows, cols, rng, 0.25)
    lo, hi = q_range(q_bits)
    rewards = [data.draw(st.integers(lo, hi)) for _ in range(3)]
    cfg = LearnConfig(algo=algo, episodes=episodes, max_steps=max_steps, n_actions=n, q_bits=q_bits, q_frac=q_bits - 2,
                      alpha_q=alpha, gamma_q=gamma, eps0=eps0, eps_min=eps_min, decay_q=decay, r_step=rewards[0],
                      r_obstacle=rewards[1], r_goal=rewards[2], seed=seed, slippery=slippery)
    q_init = rng.integers(lo, hi + 1, size=(grid.n_states, n)) if with_init else None
    check(grid, cfg, q_init)


@pytest.mark.parametrize("algo", ["q", "sarsa"])
def test_a_queue_of_runs_equals_as_many_model_runs(algo):
    """docs/spec.md section 9.7, more runs than learners: runs of very different lengths (the step
    limit cuts some, holes end others at once), so learners finish, drain and take waiting runs at
    different times; run j is the model run of agent_seed(seed, j), whichever learner took it."""
    grid = parse_map("STOT\nTTTT\nOTTE")
    cfg = LearnConfig.make(4, 9, algo=algo, seed=21, slippery=True, grid=grid)
    got, cycles, _ = check(grid, cfg, runs=21)
    steps = [r.steps for r in got]
    assert max(steps) > 2 * min(steps)


@settings(max_examples=12, deadline=None)
@given(rows=st.integers(1, 3), cols=st.integers(2, 4), n=st.sampled_from([4, 8]), algo=st.sampled_from(["q", "sarsa"]),
       map_seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 4), max_steps=st.integers(1, 8),
       runs=st.integers(8, 19), seed=st.integers(1, 2**32 - 1))
def test_random_queues_equal_the_model(rows, cols, n, algo, map_seed, episodes, max_steps, runs, seed):
    grid = random_map(rows, cols, np.random.default_rng(map_seed), 0.25)
    check(grid, LearnConfig.make(episodes, max_steps, algo=algo, seed=seed, slippery=True, n_actions=n, grid=grid),
          runs=runs)


def test_a_queue_under_back_pressure():
    """Records and table rows both wait for a slow consumer; nothing is lost or changed."""
    grid = load_map("thesis4x4")
    cfg = LearnConfig.make(3, 12, seed=8, slippery=True)
    _, free, _ = check(grid, cfg, runs=11)
    _, stalled, _ = check(grid, cfg, ready=0.4, runs=11)
    assert stalled > free
    want = learn_eight(grid, cfg, AGENTS, runs=11)
    for ready, tables_ready in ((None, 0.3), (0.3, [1]), ([0, 1, 1], [1, 0])):   # one waits, the other not
        got, cycles = learn_eight_amaranth(grid, cfg, ready=ready, tables_ready=tables_ready, runs=11)
        assert all(first_learn_difference(g, w) is None for g, w in zip(got, want)) and cycles > free


def test_bad_run_counts_are_refused_by_the_harnesses():
    grid = parse_map("STE")
    cfg = LearnConfig.make(1, 3, grid=grid)
    for runs in (5, 256, 9.0):
        with pytest.raises(ValueError, match="expected an integer 8..255"):
            learn_eight_amaranth(grid, cfg, runs=runs)


@pytest.mark.parametrize("argv, needle", [
    (["--agents", "8", "--runs", "7"], "--runs 7: expected 8..255"),
    (["--agents", "8", "--runs", "256"], "--runs 256: expected 8..255"),
    (["--runs", "9"], "--runs 9: only with --agents 8"),
    (["--agents", "4"], "--agents 4: expected 1 or 8"),
    (["--agents", "8", "--ecc", "parity", "--backend", "amaranth"], "no memory code"),
    (["--agents", "8", "--backend", "gate"], "--backend gate with --agents 8"),
])
def test_eight_learners_bad_options_exit_2(argv, needle, capsys):
    assert main(["learn", "--map", "thesis4x4", "--episodes", "3"] + argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_eight_learners_command_json_and_outputs(capsys, tmp_path):
    import json
    out = tmp_path / "q.npy"
    assert main(["learn", "--map", "thesis4x4", "--episodes", "6", "--max-steps", "20", "--slippery",
                 "--agents", "8", "--backend", "amaranth", "--json", "-o", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    grid = load_map("thesis4x4")
    want = learn_eight(grid, LearnConfig.make(6, 20, slippery=True), 8)
    assert d["agents"] == 8 and len(d["q"]) == 8 and d["saturated"] == [False] * 8
    assert d["q"] == [w.q.tolist() for w in want] and d["policy"] == [w.policy for w in want]
    assert [e["agent"] for e in d["episodes"]] == sorted(e["agent"] for e in d["episodes"])
    assert len(d["episodes"]) == 48 and d["cycles"] == schedule([w.steps for w in want], 16)[0]
    tables = np.load(tmp_path / "q.agents.npy")
    assert tables.shape == (8, 16, 4) and (np.load(out) == tables[0]).all()
    assert (tables * 2 ** 14 == np.array([w.q for w in want])).all()


def test_learn_runs_command_json(capsys):
    import json
    assert main(["learn", "--map", "thesis4x4", "--episodes", "3", "--max-steps", "10", "--slippery",
                 "--agents", "8", "--runs", "10", "--backend", "amaranth", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    want = learn_eight(load_map("thesis4x4"), LearnConfig.make(3, 10, slippery=True), 8, runs=10)
    assert d["agents"] == 8 and d["runs"] == 10 and len(d["q"]) == 10 and len(d["episodes"]) == 30
    assert d["q"] == [w.q.tolist() for w in want]


def test_qtable_init_with_a_queue_is_refused(tmp_path, capsys):
    q = tmp_path / "init.npy"
    np.save(q, np.zeros((16, 4)))
    assert main(["learn", "--map", "thesis4x4", "--episodes", "3", "--agents", "8", "--runs", "9",
                 "--qtable-init", str(q)]) == 2
    err = capsys.readouterr().err
    assert "--qtable-init with --runs 9" in err and "Traceback" not in err
