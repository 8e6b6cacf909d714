"""A cocotb testbench for the generated ``qaccel_top.v``, written from docs/spec.md alone.

It drives the Verilog the way an outside engineer would: port names and widths from
``image.json`` (docs/spec.md sections 6 and 8.3.1), ``rst`` active high and synchronous, inputs
changed on falling edges, a consumer whose ``results__ready`` stalls at random; every record
taken from ``results__payload`` is decoded with ``image.json``'s ``record_fields`` and compared
with the software model (:func:`sw.model.run`, agent 1 seeded ``seed ^ 0x9E3779B9``, section 4.3).

The run is the JSON object in the environment variable ``QACCEL_COCOTB``: ``image`` (the
path of ``image.json``), ``qtable`` (the ``.npy`` the model runs), ``episodes``, ``max_steps``,
``start`` ([a, b]), ``epsilon``, ``seed``, ``slippery``, ``ready_pct`` (percent of cycles the
consumer is ready), ``ready_seed``, ``load`` (a directory whose ``env.hex`` and ``policy.hex`` are
written through the write ports first, or null) and ``model_seed`` (the seed given to the model,
default ``seed``; another value must make the test fail). Not collected by pytest: it is run by
``test_cocotb_verilog.py`` through cocotb's runner.
"""

import json
import os
import random
from pathlib import Path

import cocotb
import numpy as np
from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, FallingEdge

from qaccel.maps import load_map
from sw.model import run as model_run

#: docs/spec.md section 4.3: agent 1's PRNG seed is the run's seed XOR this (this value if that is 0).
AGENT_SEED_XOR = 0x9E3779B9


def config():
    """The run of this simulation (see the module docstring) and the design's ``image.json``."""
    cfg = json.loads(os.environ["QACCEL_COCOTB"])
    return cfg, json.loads(Path(cfg["image"]).read_text())


def expected_records(cfg, image):
    """The model's records as ``(agent, episode, last tile code, steps, reward)``, agent 0's first."""
    grid = load_map(image["map"], start=tuple(cfg["start"]))
    q = np.load(cfg["qtable"])
    seed = cfg.get("model_seed", cfg["seed"])
    out = []
    for agent in range(image["agents"]):
        s = seed if agent == 0 else (seed ^ AGENT_SEED_XOR) or AGENT_SEED_XOR
        for r in model_run(grid, q, cfg["episodes"], cfg["max_steps"], cfg["epsilon"], s, cfg["slippery"]):
            out.append((agent, r.episode, int(r.last_tile), r.steps, r.reward))
    return out


def decode(payload, image):
    """A ``results__payload`` value as ``(agent, episode, last tile code, steps, reward)``."""
    f = {name: (payload >> off) & ((1 << w) - 1) for name, (off, w) in image["record_fields"].items()}
    return (f.get("agent", 0), f["episode"], f["last_tile"], f["steps"], f["reward"])


def check_ports(dut, image):
    """Every port ``image.json`` lists exists on the DUT with its width."""
    for name, port in image["ports"].items():
        assert len(getattr(dut, name)) == port["width"], f"port {name}: width {len(getattr(dut, name))}, " \
                                                         f"image.json {port['width']}"


async def reset(dut):
    """Idle inputs, ``rst`` high over three rising edges (synchronous), then low."""
    for name in ("start", "env_wr__en", "policy_wr__en", "results__ready"):
        getattr(dut, name).value = 0
    dut.rst.value = 1
    await ClockCycles(dut.clk, 3)
    await FallingEdge(dut.clk)
    dut.rst.value = 0
    await FallingEdge(dut.clk)
    assert (int(dut.busy.value), int(dut.done.value), int(dut.wr_ignored.value)) == (0, 0, 0)


async def load_memories(dut, image, directory):
    """Write ``env.hex`` and ``policy.hex`` of ``directory`` through the write ports, one address
    per cycle (docs/spec.md section 6.1: stored at the rising edge where ``en`` is 1 and ``busy`` 0)."""
    words = {name: [int(w, 16) for w in (Path(directory) / f"{name}.hex").read_text().split()]
             for name in ("env", "policy")}
    assert len(words["env"]) == len(words["policy"]) == image["depth"]
    for addr in range(image["depth"]):
        for name in ("env", "policy"):
            getattr(dut, f"{name}_wr__en").value = 1
            getattr(dut, f"{name}_wr__addr").value = addr
            getattr(dut, f"{name}_wr__data").value = words[name][addr]
        await FallingEdge(dut.clk)
    dut.env_wr__en.value = 0
    dut.policy_wr__en.value = 0
    await FallingEdge(dut.clk)
    assert int(dut.wr_ignored.value) == 0


async def run_and_collect(dut, cfg, image, limit):
    """Set the run, pulse ``start`` (cycle 0) and take records until ``done``; return the records
    (in the order taken) and ``cycles`` (the index of the first cycle with ``done`` = 1)."""
    dut.episodes.value = cfg["episodes"]
    dut.max_steps.value = cfg["max_steps"]
    dut.start_a.value, dut.start_b.value = cfg["start"]
    dut.epsilon.value = cfg["epsilon"]
    dut.seed.value = cfg["seed"]
    dut.slippery.value = int(cfg["slippery"])
    rng = random.Random(cfg["ready_seed"])
    dut.start.value = 1
    records, cycle = [], 0
    while True:
        await FallingEdge(dut.clk)
        cycle += 1                       # the values read now are those of cycle `cycle`
        dut.start.value = 0
        if int(dut.done.value):
            return records, cycle
        assert int(dut.busy.value), f"cycle {cycle}: busy 0 before done"
        ready = int(rng.randrange(100) < cfg["ready_pct"])
        dut.results__ready.value = ready
        # valid and payload are registers (section 5.1): the record moves at the coming rising edge
        if ready and int(dut.results__valid.value):
            records.append(decode(dut.results__payload.value.to_unsigned(), image))
        assert cycle < limit, f"no done after {limit} cycles ({len(records)} records taken)"


def expected_cycles(image, want):
    """``cycles`` with a consumer that is always ready: total steps + 2 (thesis top), + 5
    (pipelined; docs/spec.md section 8.2), max(2 N0 + 9, 2 N1 + 10) with two agents (section 4.3)."""
    steps = [sum(r[3] for r in want if r[0] == agent) for agent in range(image["agents"])]
    if image["agents"] == 2:
        return max(2 * steps[0] + 9, 2 * steps[1] + 10)
    return steps[0] + (2 if image["arch"] == "thesis" else 5)


@cocotb.test()
async def records_equal_model(dut):
    """The records streamed by the Verilog equal the model's, record for record."""
    cfg, image = config()
    check_ports(dut, image)
    Clock(dut.clk, 10, unit="ns").start()
    await reset(dut)
    if cfg.get("load"):
        await load_memories(dut, image, cfg["load"])
    want = expected_records(cfg, image)
    limit = 2 * len(want) * (cfg["max_steps"] + 4) * (100 // max(1, cfg["ready_pct"]) + 1) + 100
    got, cycles = await run_and_collect(dut, cfg, image, limit)
    got = sorted(got, key=lambda r: r[0])    # agent 0's records, then agent 1's, each in order
    for i, (g, w) in enumerate(zip(got, want)):
        assert g == w, f"record {i}: Verilog (agent, episode, tile, steps, reward) = {g}, model {w}"
    assert len(got) == len(want), f"Verilog gave {len(got)} records, model {len(want)}"
    if cfg["ready_pct"] >= 100:
        assert cycles == expected_cycles(image, want), f"cycles {cycles}, docs {expected_cycles(image, want)}"
    dut._log.info("%d records equal to the model's, cycles %d", len(got), cycles)
