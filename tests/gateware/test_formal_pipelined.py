# amaranth: UnusedElaboratable=no
"""Formal checks of the pipelined learner (gateware/formal/pipelined_*.py, docs/formal.md, "The pipelined learner").

Every property of :data:`~gateware.formal.pipelined_harness.PIPELINED_PROPERTIES` is proven by
k-induction on the default instance (2x3 grid, 4 actions, W = 4, 3-bit counters, S = 3), and every
broken variant is refuted with a trace from reset, on the property it breaks. Nothing is skipped
when a tool is missing: the UserError fails the test.
"""

import pytest
from amaranth.hdl import Fragment

from gateware.formal.broken import NoBumpCoordUnit
from gateware.formal.pipelined_broken import (PIPELINED_DEFAULT_MUTATION, PIPELINED_MUTATIONS,
                                              IgnorePSInterlockPipelined, NoFloorTwoCycleSchedule,
                                              pipelined_class_for)
from gateware.formal.pipelined_harness import PIPELINED_PROPERTIES, PipelinedFormalConfig, PipelinedHarness
from gateware.learn.pipelined import PipelinedLearner
from qaccel.flow.formal import FormalError, failed_asserts, prove_pipelined, write_pipelined_files

pytestmark = pytest.mark.formal


@pytest.mark.parametrize("prop", PIPELINED_PROPERTIES)
def test_property_proven(prop, tmp_path):
    ok, log = prove_pipelined(prop, tmp_path)
    assert ok, log[-4000:]
    assert "successful proof by k-induction" in log, log[-4000:]


def test_undecided_is_an_error(tmp_path):
    """Without its helper lemmas write_order is not 1-inductive: UNKNOWN is no pass."""
    with pytest.raises(FormalError, match="UNKNOWN"):
        prove_pipelined("write_order", tmp_path, helpers=False, depth=1)


@pytest.mark.parametrize("mutation", PIPELINED_MUTATIONS)
def test_broken_variant_refuted(mutation, tmp_path):
    prop = PIPELINED_MUTATIONS[mutation].prop
    ok, log = prove_pipelined(prop, tmp_path, broken=mutation)
    assert not ok, log[-4000:]
    assert "DONE (FAIL" in log and "BMC failed!" in log, log[-4000:]
    failed = failed_asserts(log)          # helpers are off: what fails is the property itself
    assert failed and all(f.startswith(prop + ":") for f in failed), failed


def test_covers_reached(tmp_path):
    """Non-vacuity: each property's situation (a stall on the interlock, S steps in flight, ...) is
    reachable from reset under the assumptions."""
    ok, log = prove_pipelined(PIPELINED_PROPERTIES, tmp_path, mode="cover", depth=12)
    assert ok, log[-4000:]
    assert log.count("Reached cover statement") == len(PIPELINED_PROPERTIES), log[-4000:]


def test_every_property_has_a_broken_variant():
    assert {mut.prop for mut in PIPELINED_MUTATIONS.values()} == set(PIPELINED_PROPERTIES)
    for prop, name in PIPELINED_DEFAULT_MUTATION.items():
        assert PIPELINED_MUTATIONS[name].prop == prop


def test_broken_true_is_the_default_mutation(tmp_path):
    name, path, harness = write_pipelined_files("write_order", tmp_path, broken=True)
    assert harness.mutation == "repeating_p1" in name and not harness.helpers
    assert "mode prove\ndepth 10\n" in path.read_text()


def test_names_and_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown pipelined property"):
        write_pipelined_files("lanes_disjoint", tmp_path)
    with pytest.raises(ValueError, match="unknown pipelined mutation"):
        write_pipelined_files("position", tmp_path, broken="stay_put_move")
    with pytest.raises(ValueError, match="S = 3"):
        PipelinedHarness(["write_order"], PipelinedFormalConfig(stages=5))


def test_harness_builds_the_real_learner_and_reaches_its_pipeline():
    h = PipelinedHarness(PIPELINED_PROPERTIES)
    Fragment.get(h, None)
    assert type(h.dut).__mro__[1] is PipelinedLearner
    assert len(h.dut.probe.p) == 3 and h.dut.probe.p[2].valid.name == "p3_valid"
    ins = {path for path, member, _ in h.dut.signature.flatten(h.dut) if member.flow.name == "In"}
    assert set(h.inputs) == ins and {("lagged",), ("results", "ready"), ("q_wr", "data")} <= ins


def test_broken_learners_swap_only_their_part():
    assert pipelined_class_for(None) is PipelinedLearner is pipelined_class_for("ready_ignored")
    assert pipelined_class_for("interlock_ignores_ps") is IgnorePSInterlockPipelined
    h = PipelinedHarness(["epsilon_floor"], mutation="no_epsilon_floor")
    Fragment.get(h, None)
    assert type(h.dut.probe.eps) is NoFloorTwoCycleSchedule
    assert all(type(cu) is not NoBumpCoordUnit for k in h.dut.probe.cand for cu in k.cus)
    h = PipelinedHarness(["position"], mutation="no_bump")
    Fragment.get(h, None)
    assert all(type(cu) is NoBumpCoordUnit for k in h.dut.probe.cand for cu in k.cus)
