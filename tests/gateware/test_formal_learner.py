# amaranth: UnusedElaboratable=no
"""Formal proofs of the learner top and its update datapath (gateware/formal/learner_*.py, docs/formal.md).

Every property is proven by k-induction on small instances and per property
at the thesis's widths (W = 16, 8-bit counters), and every deliberately broken
design is refuted with a trace from reset. As in test_formal.py nothing is
skipped when a tool is missing: :func:`qaccel.flow.formal.prove_learner` raises a
:class:`~qaccel.errors.UserError` naming the package and the test fails.
"""

import dataclasses

import pytest
from amaranth.hdl import Fragment

from gateware.blocks.coord_unit import CoordUnit
from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.formal import (LEARNER_DEFAULT_MUTATION, LEARNER_MUTATIONS, LEARNER_PROPERTIES, TOP_PROPERTIES,
                             LearnerFormalConfig, LearnerHarness, QUpdateHarness, learner_blocks_for)
from gateware.formal.learner_broken import NoFloorEpsilonSchedule, StayPutCoordUnit, WrappingQUpdate
from gateware.learn.learner import REGISTERS, LearnerBlocks, QLearner
from gateware.learn.q_update import QUpdate
from qaccel.flow.formal import FormalError, failed_asserts, prove_learner, write_learner_files

pytestmark = pytest.mark.formal

#: Instances every property of the top is proven at: the default (2x3, 4 actions, W = 4,
#: 3-bit counters) and a tall grid with 8 actions (diagonal bumps), W = 6 and 4-bit counters.
CONFIGS = {
    "2x3_a4_w4_c3": LearnerFormalConfig(),
    "3x2_a8_w6_c4": LearnerFormalConfig(rows=3, cols=2, n_actions=8, q_bits=6, episode_bits=4, step_bits=4),
}
#: The thesis's widths on its 4x4 grid: W = 16, 8-bit counters.
THESIS = LearnerFormalConfig(rows=4, cols=4, n_actions=4, q_bits=16, episode_bits=8, step_bits=8)


def _check_pass(ok, log):
    assert ok, log[-4000:]
    assert "successful proof by k-induction" in log, log[-4000:]


@pytest.mark.parametrize("config", CONFIGS.values(), ids=CONFIGS.keys())
@pytest.mark.parametrize("prop", TOP_PROPERTIES)
def test_property_proven(prop, config, tmp_path):
    _check_pass(*prove_learner(prop, tmp_path, config=config))


@pytest.mark.parametrize("prop", TOP_PROPERTIES)
def test_property_proven_at_thesis_widths(prop, tmp_path):
    _check_pass(*prove_learner(prop, tmp_path, config=THESIS))


@pytest.mark.parametrize("q_bits", [2, 4, 8, 16, 32])
def test_update_exact_proven(q_bits, tmp_path):
    """QUpdate alone, all inputs free, against the exact update in wide arithmetic."""
    _check_pass(*prove_learner("update_exact", tmp_path, config=LearnerFormalConfig(q_bits=q_bits)))


@pytest.mark.parametrize("prop", LEARNER_PROPERTIES)
def test_one_inductive(prop, tmp_path):
    """With the helper lemmas every property is 1-inductive (depth 4 is a margin)."""
    _check_pass(*prove_learner(prop, tmp_path, depth=1))


def test_undecided_is_an_error(tmp_path):
    """Without its helper lemmas the stream property is not 1-inductive: UNKNOWN is no pass."""
    with pytest.raises(FormalError, match="UNKNOWN"):
        prove_learner("stream", tmp_path, helpers=False, depth=1)


@pytest.mark.parametrize("config", CONFIGS.values(), ids=CONFIGS.keys())
def test_covers_reached(config, tmp_path):
    """Non-vacuity: a situation each property is about is reachable from reset under the assumptions."""
    ok, log = prove_learner(TOP_PROPERTIES, tmp_path, config=config, mode="cover", depth=16)
    assert ok, log[-4000:]
    assert log.count("Reached cover statement") == len(TOP_PROPERTIES) + 1, log[-4000:]   # two of saturation


def test_update_covers_reached(tmp_path):
    ok, log = prove_learner("update_exact", tmp_path, mode="cover", depth=1)
    assert ok and log.count("Reached cover statement") == 3, log[-4000:]


@pytest.mark.parametrize("mutation", LEARNER_MUTATIONS)
def test_broken_variant_refuted(mutation, tmp_path):
    prop = LEARNER_MUTATIONS[mutation].prop
    ok, log = prove_learner(prop, tmp_path, broken=mutation)
    assert not ok, log[-4000:]
    assert "DONE (FAIL" in log and "BMC failed!" in log, log[-4000:]
    # Helpers are off for broken designs: what fails is the property itself.
    failed = failed_asserts(log)
    assert failed and all(f.startswith(prop + ":") for f in failed), failed


@pytest.mark.parametrize("prop", LEARNER_PROPERTIES)
def test_broken_true_is_the_default_mutation(prop, tmp_path):
    assert LEARNER_MUTATIONS[LEARNER_DEFAULT_MUTATION[prop]].prop == prop
    name, path, harness = write_learner_files(prop, tmp_path, broken=True)
    assert harness.mutation == LEARNER_DEFAULT_MUTATION[prop] and LEARNER_DEFAULT_MUTATION[prop] in name
    assert not harness.helpers and "depth 10" in path.read_text()


def test_every_property_has_a_broken_variant():
    assert {mut.prop for mut in LEARNER_MUTATIONS.values()} == set(LEARNER_PROPERTIES)


def test_names_and_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown learner property"):
        prove_learner("prng_nonzero", tmp_path)
    with pytest.raises(ValueError, match="unknown learner mutation"):
        prove_learner("position", tmp_path, broken="seed_truncated")
    with pytest.raises(ValueError, match="cannot be checked together"):
        write_learner_files(["update_exact", "position"], tmp_path)
    with pytest.raises(ValueError, match="QUpdate alone"):
        LearnerHarness(["saturation"], mutation="wrapping_update")
    with pytest.raises(ValueError, match="learner top"):
        QUpdateHarness(mutation="wrapping_now_update")
    with pytest.raises(ValueError, match="QUpdateHarness"):
        LearnerHarness(["update_exact"])


def test_unmutated_harness_uses_the_real_blocks():
    h = LearnerHarness(TOP_PROPERTIES)
    Fragment.get(h, None)
    assert set(REGISTERS) <= set(h.dut.registers)
    kinds = {name: type(inst) for name, inst in h.dut.instances.items()}
    assert kinds["coord_unit"] is CoordUnit and kinds["epsilon_schedule"] is EpsilonSchedule
    assert kinds["late_update"] is kinds["now_update"] is QUpdate
    h = LearnerHarness(["saturation"], mutation="wrapping_late_update")
    Fragment.get(h, None)
    assert type(h.dut.instances["late_update"]) is WrappingQUpdate
    assert type(h.dut.instances["now_update"]) is QUpdate
    for mutation, kind in ((None, QUpdate), ("wrapping_update", WrappingQUpdate)):
        h = QUpdateHarness(mutation=mutation)
        Fragment.get(h, None)
        assert type(h.dut) is kind


def test_every_input_is_free():
    """The harness drives every input of the learner from an input of its own."""
    h = LearnerHarness(["position"])
    Fragment.get(h, None)
    ins = {path for path, member, _ in h.dut.signature.flatten(h.dut) if member.flow.name == "In"}
    assert set(h.inputs) == ins and len(h.ports()) == len(ins)
    assert {("env_wr", "en"), ("q_wr", "data"), ("results", "ready"), ("mode",), ("sarsa",)} <= ins


def test_learner_blocks_hook():
    assert learner_blocks_for(None) == LearnerBlocks() == learner_blocks_for("ready_ignored")
    assert learner_blocks_for("no_epsilon_floor") == dataclasses.replace(
        LearnerBlocks(), epsilon_schedule=NoFloorEpsilonSchedule)
    dut = QLearner(2, 3, 4, 4, blocks=learner_blocks_for("stay_put_move"))
    Fragment.get(dut, None)
    assert type(dut.instances["coord_unit"]) is StayPutCoordUnit
    with pytest.raises(ValueError, match="QUpdate alone"):
        learner_blocks_for("narrow_difference")


def test_epsilon_schedule_exposes_its_second_register():
    """The harness reads the schedule's precomputed threshold through a public output, not by walking
    the elaborated statements."""
    dut = QLearner(2, 3, 4, 4)
    Fragment.get(dut, None)
    e_next = dut.instances["epsilon_schedule"].e_next
    assert len(e_next) == 16