# amaranth: UnusedElaboratable=no
"""The trace port's ``chosen`` action (before the slip) beside the executed ``action``: what the
episode pictures draw as slips. Checked against a hand-worked slip table and the model."""

from dataclasses import astuple

import pytest

from qaccel.actions import action_set
from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.prng import slip_draw, xorshift32
from qaccel.qtable import from_gymnasium
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import simulate_amaranth
from qaccel.thesis import FIG_3_9_GYM
from qaccel.word import greedy_actions
from sw.model import run as model_run

#: docs/spec.md section 7, 4 actions: chosen -> (k = 1 counter-clockwise, k = 2 clockwise).
SLIP_4 = {0: (3, 2), 1: (2, 3), 2: (0, 1), 3: (1, 0)}


def hardware_trace(grid, q, run):
    trace = []
    records, _ = simulate_amaranth(pack(grid, q), grid.start, run, trace=trace)
    return records, trace


@pytest.mark.parametrize("arch", ["thesis", "pipelined"])
def test_slippery_trace_shows_each_slip_as_the_spec_table_says(arch):
    grid = load_map("thesis4x4")
    q = from_gymnasium(FIG_3_9_GYM)
    run = RunConfig.make(6, 100, seed=2022, slippery=True, arch=arch)
    records, trace = hardware_trace(grid, q, run)
    policy = greedy_actions(q)
    x, start = run.seed, tuple(grid.start)
    pos = start
    slips = 0
    for t in trace:
        x = xorshift32(x)                     # one draw per step (docs/spec.md section 7)
        assert t.chosen == policy[grid.state(*pos)]  # no epsilon: the policy's action
        k = slip_draw(x)
        assert t.action == (t.chosen if k == 0 else SLIP_4[t.chosen][k - 1])
        slips += t.action != t.chosen
        pos = start if t.tile.name in "OE" or t.step == run.max_steps else (t.a, t.b)
    assert slips > 0
    want = []
    assert records == model_run(grid, q, 6, 100, 0, 2022, True, trace=want)
    assert [tuple(t) for t in trace] == [astuple(s) for s in want]


@pytest.mark.parametrize("arch", ["thesis", "pipelined"])
def test_epsilon_changes_chosen_and_no_slip_keeps_it(arch):
    """Without slip the executed action is the chosen one; epsilon's random actions are chosen ones."""
    grid = load_map("thesis4x4")
    q = from_gymnasium(FIG_3_9_GYM)
    _, trace = hardware_trace(grid, q, RunConfig.make(3, 30, epsilon=40000, seed=9, arch=arch))
    assert all(t.action == t.chosen for t in trace)
    policy = greedy_actions(q)
    pos = tuple(grid.start)
    off_policy = 0
    for t in trace:
        off_policy += t.chosen != policy[grid.state(*pos)]
        pos = tuple(grid.start) if t.tile.name in "OE" or t.step == 30 else (t.a, t.b)
    assert off_policy > 0
    assert set(range(action_set(4).n)) >= {t.chosen for t in trace}
