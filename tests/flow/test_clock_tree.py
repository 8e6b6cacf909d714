"""The layout's clock tree (qaccel/layout/netlist.py): a clock with more than CLOCK_TREE_MIN_SINKS
flip-flops is split into buffers of at most CLOCK_FANOUT loads, every flip-flop still clocked from
the clk port through them; a smaller design keeps one clock net. Checked on hand-made netlists by
following every clock pin of the BLIF back to the port."""

import json

import pytest

from qaccel.layout.netlist import CLOCK_BLOCK, CLOCK_BUFFER, CLOCK_FANOUT, CLOCK_TREE_MIN_SINKS, write_blif
from qaccel.synth.liberty import read_liberty
from qaccel.tools import require


def flops(n):
    """A flat Yosys JSON netlist: ``n`` DFFPOSX1 in a shift chain from port d to port q, clocked by clk."""
    cells = {f"$flatten\\chain.$dff${k}": {"type": "DFFPOSX1", "connections": {"CLK": [2], "D": [10 + k], "Q": [11 + k]}}
             for k in range(n)}
    ports = {"clk": {"direction": "input", "bits": [2]}, "d": {"direction": "input", "bits": [10]},
             "q": {"direction": "output", "bits": [10 + n]}}
    return {"modules": {"top": {"ports": ports, "cells": cells}}}


def gates(blif_text):
    """[(type, {pin: net})] of the BLIF's .gate lines."""
    out = []
    for line in blif_text.splitlines():
        if line.startswith(".gate "):
            _, kind, *pins = line.split()
            out.append((kind, dict(p.split("=", 1) for p in pins)))
    return out


@pytest.mark.parametrize("n", [CLOCK_TREE_MIN_SINKS + 1, 3 * CLOCK_TREE_MIN_SINKS + 7])
def test_a_large_clock_becomes_a_tree(tmp_path, n):
    lib = read_liberty(require("osu018-liberty"))
    (tmp_path / "flat.json").write_text(json.dumps(flops(n)))
    nl = write_blif(tmp_path / "flat.json", "top", ["chain"], tmp_path / "top.blif", lib)
    g = gates((tmp_path / "top.blif").read_text())
    bufs = [p for kind, p in g if kind == CLOCK_BUFFER]
    a_in, a_out = lib[CLOCK_BUFFER].pin("input"), lib[CLOCK_BUFFER].pin("output")
    parent = {p[a_out]: p[a_in] for p in bufs}
    loads = {}
    for kind, p in g:
        for pin, net in p.items():
            if (kind == "DFFPOSX1" and pin == "CLK") or (kind == CLOCK_BUFFER and pin == a_in):
                loads[net] = loads.get(net, 0) + 1
    assert max(loads.values()) <= CLOCK_FANOUT and len(bufs) >= n // CLOCK_FANOUT
    for kind, p in g:
        if kind == "DFFPOSX1":
            net, depth = p["CLK"], 0
            while net != "clk":
                net, depth = parent[net], depth + 1
                assert depth < 10
            assert depth >= 1
    assert nl.cells == n + len(bufs)
    assert sum(1 for _, _, block in nl.instances.values() if block == CLOCK_BLOCK) == len(bufs)


def test_a_small_clock_stays_one_net(tmp_path):
    (tmp_path / "flat.json").write_text(json.dumps(flops(CLOCK_TREE_MIN_SINKS)))
    nl = write_blif(tmp_path / "flat.json", "top", ["chain"], tmp_path / "top.blif")
    g = gates((tmp_path / "top.blif").read_text())
    assert all(kind == "DFFPOSX1" and p["CLK"] == "clk" for kind, p in g) and nl.cells == CLOCK_TREE_MIN_SINKS
