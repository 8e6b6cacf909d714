"""The pipelined top (docs/spec.md section 4.2) through the Verilog flow: lint, Icarus, Verilator and
the OSU018 gate-level netlist against the model, and its memories in iCE40 block RAM."""

import subprocess

import numpy as np
import pytest

from qaccel.pack import pack
from qaccel.runconfig import RUN_LATENCY, RunConfig
from qaccel.backends.verilator.inference import simulate_verilator
from qaccel.backends.iverilog.inference import gate_netlist, simulate_gate, simulate_iverilog
from qaccel.synth import synthesize
from qaccel.backends.verilog import TOP, build_top, lint_argv, write_verilog
from sw.model import run as model

from test_verilog import case

ARCH = "pipelined"


def _run(episodes, max_steps, epsilon=0, seed=1, slippery=False, **kw):
    return RunConfig.make(episodes, max_steps, epsilon, seed, slippery, arch=ARCH, **kw)


@pytest.mark.parametrize("rows,cols,n_actions", [(4, 4, 4), (5, 7, 8), (32, 32, 4)])
def test_pipelined_lint_clean(tmp_path, rows, cols, n_actions):
    grid, q = case(rows, cols, n_actions, 1)
    paths = write_verilog(pack(grid, q), _run(1, 1), tmp_path)
    p = subprocess.run(lint_argv(paths["top"]), capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("rows,cols,n_actions,seed", [(4, 4, 4, 1), (5, 7, 8, 2), (16, 16, 8, 3), (1, 9, 4, 4)])
def test_pipelined_iverilog_equals_model(tmp_path, rows, cols, n_actions, seed):
    grid, q = case(rows, cols, n_actions, seed)
    run = _run(12, 60, epsilon=12000, seed=seed + 10, slippery=bool(seed % 2))
    want = model(grid, q, 12, 60, 12000, seed + 10, bool(seed % 2))
    records, cycles = simulate_iverilog(pack(grid, q), grid.start, run, workdir=tmp_path)
    assert records == want
    assert cycles == sum(r.steps for r in want) + RUN_LATENCY[ARCH]


def test_pipelined_iverilog_stalling_consumer(tmp_path):
    grid, q = case(8, 8, 8, 5)
    run = _run(300, 40, epsilon=30000, seed=9, slippery=True)
    want = model(grid, q, 300, 40, 30000, 9, True)
    records, cycles = simulate_iverilog(pack(grid, q), grid.start, run, workdir=tmp_path, ready_pct=35)
    assert records == want
    assert cycles > sum(r.steps for r in want) + RUN_LATENCY[ARCH]


@pytest.mark.parametrize("load", [False, True], ids=["inline", "loaded"])
def test_pipelined_verilator_equals_model(tmp_path, load):
    grid, q = case(5, 7, 4, 7)
    run = _run(400, 100, epsilon=6553, seed=3, slippery=True)
    want = model(grid, q, 400, 100, 6553, 3, True)
    records, cycles = simulate_verilator(pack(grid, q), grid.start, run, workdir=tmp_path, load=load,
                                         ready_pct=100 if load else 60, cache=tmp_path / "cache")
    assert records == want
    steps = sum(r.steps for r in want)
    assert cycles == steps + RUN_LATENCY[ARCH] if load else cycles > steps + RUN_LATENCY[ARCH]


def test_pipelined_gate_level_equals_model(tmp_path):
    grid0, q0 = case(4, 4, 4, 11)
    widths = _run(15, 200, step_bits=8)
    netlist = gate_netlist(pack(grid0, q0), widths, tmp_path / "synth")
    rng = np.random.default_rng(12)
    for i in range(3):
        grid, q = case(4, 4, 4, 20 + i)
        episodes, max_steps = int(rng.integers(1, 16)), int(rng.integers(1, 201))
        cfg = _run(episodes, max_steps, epsilon=20000 * i, seed=5 + i, slippery=bool(i % 2), step_bits=8)
        want = model(grid, q, episodes, max_steps, 20000 * i, 5 + i, bool(i % 2))
        records, cycles = simulate_gate(pack(grid, q), grid.start, cfg, netlist=netlist,
                                        workdir=tmp_path / f"run{i}", ready_pct=100 if i < 2 else 50)
        assert records == want, i
        if i < 2:
            assert cycles == sum(r.steps for r in want) + RUN_LATENCY[ARCH]


def test_memories_go_to_ice40_block_ram_only_when_read_synchronously(tmp_path):
    """Yosys maps both memories of the pipelined top to iCE40 EBR (SB_RAM40_4K); the thesis top's
    asynchronous reads cannot use it and stay flip-flops."""
    grid, q = case(8, 8, 4, 3)
    image = pack(grid, q)
    where = {}
    for arch in ("thesis", "pipelined"):
        rep = synthesize(build_top(image, RunConfig.make(1, 1, arch=arch)), TOP, tmp_path / arch,
                         fpga="ice40-up5k", asic=False)
        f = rep.fpga[0]
        where[arch] = {m.memory.rsplit(".", 2)[-2]: m.mapped_to for m in f.memories}
        if arch == "pipelined":
            assert f.brams == 2 and f.yosys_cells.get("SB_RAM40_4K") == 2
    assert where["pipelined"] == {"env_sram": "$__ICE40_RAM4K_", "action_sram": "$__ICE40_RAM4K_"}
    assert set(where["thesis"].values()) == {"flip-flops"}


@pytest.mark.parametrize("action", [0, 2, 4])
def test_pipelined_iverilog_constant_inputs_from_power_up(tmp_path, action):
    """A start at (0, 0) and a policy that bumps into the corner forever: signals that never change
    after power-up must not stay X under Icarus (its ``always @*`` blocks run only on a change)."""
    from conftest import q_for_actions
    from qaccel.maps import parse_map
    grid = parse_map("STTT\nTTTT\nTTTE")
    q = q_for_actions(grid, 8, action)
    want = model(grid, q, 3, 7)
    records, _ = simulate_iverilog(pack(grid, q), grid.start, _run(3, 7), workdir=tmp_path)
    assert records == want


@pytest.mark.parametrize("rows,cols,n_actions", [(4, 4, 4), (32, 32, 8)])
def test_two_agents_lint_clean(tmp_path, rows, cols, n_actions):
    grid, q = case(rows, cols, n_actions, 1)
    paths = write_verilog(pack(grid, q), RunConfig.make(1, 1, arch=ARCH, agents=2), tmp_path)
    p = subprocess.run(lint_argv(paths["top"]), capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("backend", ["iverilog", "verilator"])
def test_two_agents_stalling_consumer(tmp_path, backend):
    """Both agents under a consumer ready 40% of the time: per agent, the model's records."""
    from qaccel.runs.inference import run_model
    grid, q = case(5, 7, 8, 9)
    run = RunConfig.make(60, 40, epsilon=20000, seed=4, slippery=True, arch=ARCH, agents=2)
    sim = simulate_iverilog if backend == "iverilog" else simulate_verilator
    kwargs = {} if backend == "iverilog" else {"cache": tmp_path / "cache"}
    records, cycles = sim(pack(grid, q), grid.start, run, workdir=tmp_path, ready_pct=40, **kwargs)
    want = run_model(grid, q, run)
    assert records == want and {r.agent for r in records} == {0, 1}
    n0, n1 = (sum(r.steps for r in want if r.agent == a) for a in (0, 1))
    assert cycles > max(2 * n0 + 9, 2 * n1 + 10)
