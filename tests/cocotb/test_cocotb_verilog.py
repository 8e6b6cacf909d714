"""The generated Verilog under an outside user's cocotb testbench (Icarus), equal to the model.

Each case writes the Verilog with the ``qaccel verilog`` command line into a temporary
directory, builds ``qaccel_top.v`` with cocotb's Icarus runner and runs
``qaccel_cocotb_tb.py`` (ports and widths from ``image.json``, docs/spec.md section 8.3.1) on it;
the testbench compares every record with :func:`sw.model.run`. The last case gives the model
the wrong seed and checks that the testbench then fails.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cocotb_tools.check_results import get_results
from cocotb_tools.runner import get_runner

from sw.model import run as model_run
from qaccel.maps import load_map

HERE = Path(__file__).resolve().parent
TB_MODULE = "qaccel_cocotb_tb"

#: (id, ``qaccel verilog`` options, run): every case on thesis4x4 from its start (0, 0).
CASES = [
    ("thesis-greedy", [], dict(episodes=5, max_steps=100, epsilon=0, seed=1, slippery=False, ready_pct=100)),
    ("thesis-slippery", [], dict(episodes=25, max_steps=60, epsilon=6000, seed=11, slippery=True, ready_pct=55)),
    ("pipelined-greedy", ["--arch", "pipelined"],
     dict(episodes=5, max_steps=100, epsilon=0, seed=1, slippery=False, ready_pct=100)),
    ("pipelined-slippery", ["--arch", "pipelined"],
     dict(episodes=25, max_steps=60, epsilon=6000, seed=11, slippery=True, ready_pct=55)),
    ("two-agents-slippery", ["--arch", "pipelined", "--agents", "2"],
     dict(episodes=12, max_steps=60, epsilon=3000, seed=5, slippery=True, ready_pct=100)),
]


def qaccel(*args):
    """Run the ``qaccel`` command line (as a user would); fail the test on a non-zero exit."""
    p = subprocess.run([sys.executable, "-m", "qaccel.cli", *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def write_design(tmp_path, q, options):
    """``qaccel verilog`` of thesis4x4 with the Q-table ``q`` into ``tmp_path/v``; the directory."""
    np.save(tmp_path / "q.npy", q)
    qaccel("verilog", "--map", "thesis4x4", "--qtable", tmp_path / "q.npy", "-o", tmp_path / "v", *options)
    return tmp_path / "v"


def simulate(tmp_path, vdir, run, qtable, load=None, model_seed=None):
    """Build ``vdir/qaccel_top.v`` with cocotb's Icarus runner and run the testbench on ``run``
    (the model runs ``qtable``); return the path of cocotb's results file. Under pytest the
    runner exits (SystemExit) when the testbench fails."""
    image = json.loads((vdir / "image.json").read_text())
    cfg = dict(run, image=str(vdir / "image.json"), qtable=str(qtable), start=image["start"], ready_seed=7,
               load=None if load is None else str(load), model_seed=run["seed"] if model_seed is None else model_seed)
    runner = get_runner("icarus")
    build = tmp_path / "sim_build"
    runner.build(sources=[vdir / "qaccel_top.v"], hdl_toplevel=image["top"], build_dir=build, always=True)
    results = build / "results.xml"
    runner.test(test_module=TB_MODULE, hdl_toplevel=image["top"], build_dir=build, test_dir=build,
                results_xml=str(results), extra_env={"QACCEL_COCOTB": json.dumps(cfg)})
    return results


@pytest.mark.parametrize("options,run", [pytest.param(o, r, id=i) for i, o, r in CASES])
def test_cocotb_records_equal_model(tmp_path, thesis_q, options, run):
    vdir = write_design(tmp_path, thesis_q, options)
    assert get_results(simulate(tmp_path, vdir, run, tmp_path / "q.npy")) == (1, 0)


def test_cocotb_loads_the_memories_through_the_write_ports(tmp_path, thesis_q):
    """Verilog built for another table, then thesis Fig 3.9's ``qaccel pack`` images written
    through ``env_wr``/``policy_wr``: the records are the Fig 3.9 table's."""
    other = np.random.default_rng(3).normal(size=thesis_q.shape)
    vdir = write_design(tmp_path, other, [])
    np.save(tmp_path / "fig39.npy", thesis_q)
    qaccel("pack", "--map", "thesis4x4", "--qtable", tmp_path / "fig39.npy", "-o", tmp_path / "img")
    run = dict(episodes=15, max_steps=60, epsilon=2000, seed=3, slippery=True, ready_pct=80)
    grid = load_map("thesis4x4")
    args = (run["episodes"], run["max_steps"], run["epsilon"], run["seed"], run["slippery"])
    assert model_run(grid, thesis_q, *args) != model_run(grid, other, *args)  # the load matters
    results = simulate(tmp_path, vdir, run, tmp_path / "fig39.npy", load=tmp_path / "img")
    assert get_results(results) == (1, 0)


def test_cocotb_testbench_fails_when_verilog_and_model_disagree(tmp_path, thesis_q):
    """The model given another seed than the Verilog: the testbench must report the difference."""
    vdir = write_design(tmp_path, thesis_q, [])
    run = dict(episodes=10, max_steps=60, epsilon=6000, seed=11, slippery=True, ready_pct=100)
    results = tmp_path / "sim_build" / "results.xml"
    with pytest.raises(SystemExit):
        simulate(tmp_path, vdir, run, tmp_path / "q.npy", model_seed=12)
    assert get_results(results) == (1, 1)
    assert "model" in results.read_text()
