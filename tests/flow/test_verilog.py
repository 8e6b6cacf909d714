"""The generated Verilog: lint-clean, and under Icarus equal to the reference model."""

import subprocess

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from qaccel.maps import random_map
from qaccel.pack import pack, write_image
from qaccel.runconfig import RunConfig
from qaccel.backends.iverilog.inference import parse_output, plusargs, run_icarus, simulate_iverilog
from qaccel.backends.verilog import lint_argv, write_verilog
from sw.model import run as model

SIZES = [(4, 4), (8, 8), (16, 16), (32, 32), (1, 9), (7, 1), (5, 7)]


def case(rows, cols, n_actions, seed):
    rng = np.random.default_rng(seed)
    grid = random_map(rows, cols, rng, obstacle_density=0.15)
    a, b = int(rng.integers(rows)), int(rng.integers(cols))
    if grid.tiles[a, b] in (0, 1):
        grid = grid.with_start((a, b))
    return grid, rng.normal(size=(grid.n_states, n_actions))


@pytest.mark.parametrize("rows,cols,n_actions", [(4, 4, 4), (5, 7, 8), (32, 32, 4)])
def test_lint_clean_with_documented_waivers(tmp_path, rows, cols, n_actions):
    grid, q = case(rows, cols, n_actions, 1)
    paths = write_verilog(pack(grid, q), RunConfig.make(1, 1), tmp_path)
    p = subprocess.run(lint_argv(paths["top"]), capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("n_actions", [4, 8])
@settings(max_examples=2)
@given(seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 12), max_steps=st.integers(1, 255),
       epsilon=st.sampled_from([0, 0, 1, 6553, 40000, 65535]), slippery=st.booleans(),
       prng_seed=st.integers(1, 2**32 - 1))
def test_iverilog_equals_model(tmp_path_factory, size, n_actions, seed, episodes, max_steps,
                               epsilon, slippery, prng_seed):
    grid, q = case(*size, n_actions, seed)
    run = RunConfig.make(episodes, max_steps, epsilon, prng_seed, slippery)
    want = model(grid, q, episodes, max_steps, epsilon, prng_seed, slippery)
    records, cycles = simulate_iverilog(pack(grid, q), grid.start, run,
                                        workdir=tmp_path_factory.mktemp("iv"))
    assert records == want
    assert cycles == sum(r.steps for r in want) + 2


def test_stalling_consumer_and_wide_counters(tmp_path):
    grid, q = case(8, 8, 8, 5)
    run = RunConfig.make(300, 40, epsilon=30000, seed=9, slippery=True)  # 9-bit episode counter
    assert run.episode_bits == 9
    want = model(grid, q, 300, 40, 30000, 9, True)
    records, cycles = simulate_iverilog(pack(grid, q), grid.start, run, workdir=tmp_path, ready_pct=35)
    assert records == want
    assert cycles > sum(r.steps for r in want) + 2  # the stalls cost cycles


def test_reload_through_write_ports(tmp_path):
    """Verilog built for map A, then map B's images written through the SRAM write ports."""
    grid_a, q_a = case(8, 8, 4, 11)
    grid_b, q_b = case(8, 8, 4, 12)
    run = RunConfig.make(10, 60, epsilon=5000, seed=3, slippery=True)
    paths = write_verilog(pack(grid_a, q_a), run, tmp_path)
    write_image(pack(grid_b, q_b), tmp_path)  # env.hex / policy.hex of map B
    out = run_icarus([paths["tb"].name, paths["top"].name], tmp_path,
                     plusargs(grid_b.start, run, load=True), "reload")
    records, _ = parse_output(out, run, "reload")
    assert records == model(grid_b, q_b, 10, 60, 5000, 3, True)
    assert records != model(grid_a, q_a, 10, 60, 5000, 3, True)


@pytest.mark.parametrize("backend", ["amaranth", "iverilog"])
def test_cli_hardware_backends_print_the_model_records(tmp_path, capsys, thesis_q, backend):
    import json
    from qaccel.cli import main
    qf = tmp_path / "q.npy"
    np.save(qf, thesis_q)
    args = ["sim", "--map", "thesis4x4", "--qtable", str(qf), "--episodes", "6", "--max-steps", "100",
            "--slippery", "--seed", "11", "--epsilon", "3000", "--json"]
    assert main(args + ["--backend", backend]) == 0
    hw = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    sw = json.loads(capsys.readouterr().out)
    assert hw["episodes"] == sw["episodes"] and hw["backend"] == backend
    assert hw["cycles"] == sum(r["steps"] for r in sw["episodes"]) + 2


def test_verilog_command(tmp_path, capsys, thesis_q):
    from qaccel.cli import main
    qf = tmp_path / "q.npy"
    np.save(qf, thesis_q)
    assert main(["verilog", "--map", "thesis4x4", "--qtable", str(qf), "-o", str(tmp_path / "v")]) == 0
    names = sorted(p.name for p in (tmp_path / "v").iterdir())
    assert names == ["env.hex", "image.json", "policy.hex", "qaccel_top.v", "tb_qaccel.v"]
    assert "module qaccel_top" in (tmp_path / "v" / "qaccel_top.v").read_text()


def verilog_ports(text, module):
    """``{name: {"dir", "width"}}`` of ``module``'s ports as declared in the Verilog ``text``."""
    import re
    header, body = re.search(r"module %s\((.*?)\);(.*?)endmodule" % module, text, re.S).groups()
    decl = {name: {"dir": d, "width": int(msb) + 1 if msb else 1}
            for d, msb, name in re.findall(r"^\s*(input|output)\s+(?:\[(\d+):0\]\s+)?(\w+);", body, re.M)}
    return {name.strip(): decl[name.strip()] for name in header.split(",")}


@pytest.mark.parametrize("arch,agents,ecc", [("thesis", 1, "none"), ("pipelined", 1, "none"),
                                             ("pipelined", 2, "none"), ("thesis", 1, "secded")])
def test_timescale_and_image_json_describe_the_module(tmp_path, thesis_q, arch, agents, ecc):
    """qaccel_top.v opens with a timescale; image.json's counter widths, record layout and ports
    (docs/spec.md sections 6 and 8.3.1) are those of the module it was written with."""
    import json
    from qaccel.maps import load_map
    from qaccel.record import field_slices
    run = RunConfig.make(1, 1, episode_bits=9, step_bits=7, arch=arch, agents=agents, ecc=ecc)
    paths = write_verilog(pack(load_map("thesis4x4"), thesis_q), run, tmp_path)
    text = paths["top"].read_text()
    assert text.splitlines()[0] == "`timescale 1ns/1ps"
    meta = json.loads(paths["image.json"].read_text())
    assert (meta["episode_bits"], meta["step_bits"], meta["arch"], meta["agents"], meta["ecc"]) == \
        (9, 7, arch, agents, ecc)
    assert meta["ports"] == verilog_ports(text, meta["top"])
    assert list(meta["ports"])[:2] == ["clk", "rst"]
    slices = field_slices(9, 7, 1 if agents == 2 else 0, ecc != "none")
    assert meta["record_fields"] == {k: list(v) for k, v in slices.items()}
    assert meta["record_bits"] == meta["ports"]["results__payload"]["width"] == sum(w for _, w in slices.values())
    assert meta["depth"] == 16 and meta["word_bits"] == meta["ports"]["policy_wr__data"]["width"]
