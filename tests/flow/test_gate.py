"""The synthesised OSU018 netlist (gate level, with the OSU cell models) equals the model.

The netlist depends only on the geometry, the action count and the widths:
memory contents are written through the SRAM write ports by the testbench. So
one synthesis per configuration serves many random maps and tables.
"""

import numpy as np
import pytest

from qaccel.errors import UserError
from qaccel.maps import random_map
from qaccel.pack import pack
from qaccel.runconfig import RunConfig
from qaccel.backends.iverilog.inference import gate_netlist, simulate_gate
from sw.model import run as model

#: (rows, cols, actions, episode_bits): the 9-bit case checks a counter wider than the thesis's.
CONFIGS = [(4, 4, 4, 8), (5, 7, 8, 9), (8, 8, 8, 8), (16, 16, 4, 8), (32, 32, 8, 8)]


def random_case(rows, cols, n_actions, rng):
    grid = random_map(rows, cols, rng, obstacle_density=0.15)
    return grid, rng.normal(size=(grid.n_states, n_actions))


@pytest.mark.parametrize("rows,cols,n_actions,episode_bits", CONFIGS)
def test_gate_level_equals_model(tmp_path, rows, cols, n_actions, episode_bits):
    rng = np.random.default_rng(rows * 100 + cols * 10 + n_actions)
    widths = RunConfig.make(15, 200, episode_bits=episode_bits, step_bits=8)
    grid0, q0 = random_case(rows, cols, n_actions, rng)
    netlist = gate_netlist(pack(grid0, q0), widths, tmp_path / "synth")
    for i in range(4 if rows < 32 else 2):
        grid, q = random_case(rows, cols, n_actions, rng)
        episodes = int(rng.integers(1, 16)) + (300 if episode_bits > 8 and i == 0 else 0)
        max_steps = int(rng.integers(1, 201))
        epsilon = int(rng.choice([0, 65535, rng.integers(0, 65536)]))
        slippery, seed = bool(i % 2), int(rng.integers(1, 2**32))
        cfg = RunConfig.make(episodes, max_steps, epsilon, seed, slippery, episode_bits=episode_bits, step_bits=8)
        want = model(grid, q, episodes, max_steps, epsilon, seed, slippery)
        records, cycles = simulate_gate(pack(grid, q), grid.start, cfg, netlist=netlist,
                                        workdir=tmp_path / f"run{i}", ready_pct=100 if i < 2 else 50)
        assert records == want, (i, grid.letters())
        if i < 2:
            assert cycles == sum(r.steps for r in want) + 2
    wrong = RunConfig.make(2, 10, episode_bits=episode_bits + 1, step_bits=8)
    with pytest.raises(UserError, match="port episodes is"):
        simulate_gate(pack(grid0, q0), grid0.start, wrong, netlist=netlist, workdir=tmp_path / "wrong")


def test_sim_command_gate_backend_synthesises_first(tmp_path, capsys, thesis_q):
    """`qaccel sim --backend gate` (no netlist given): simulate() synthesises explicitly, then runs it."""
    import json
    from qaccel.cli import main
    qf = tmp_path / "q.npy"
    np.save(qf, thesis_q)
    args = ["sim", "--map", "thesis4x4", "--qtable", str(qf), "--episodes", "3", "--max-steps", "30",
            "--slippery", "--seed", "3", "--json"]
    assert main(args + ["--backend", "gate"]) == 0
    hw = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    sw = json.loads(capsys.readouterr().out)
    assert hw["episodes"] == sw["episodes"] and hw["backend"] == "gate"
