# amaranth: UnusedElaboratable=no
"""Bounded model checking of the eight-learner top (gateware/formal/eight_harness.py, docs/formal.md).

Every property holds for EIGHT_DEPTH cycles from reset with every input free (the map, the eight
tables, the hyperparameters, the consumer's ready, SARSA or Q-learning), every cover is reached
in that bound (the checks are not vacuous), and every broken variant is refuted with a trace.
Nothing is skipped when a tool is missing: :func:`qaccel.flow.formal.prove_eight` raises a
:class:`~qaccel.errors.UserError` naming the package and the test fails.
"""

import pytest

from gateware.formal.eight_harness import EIGHT_DEFAULT_MUTATION, EIGHT_PROPERTIES, EightHarness
from gateware.formal.eight_broken import EIGHT_MUTATIONS as MUTATIONS
from qaccel.flow.formal import failed_asserts, prove_eight

pytestmark = pytest.mark.formal


@pytest.mark.parametrize("prop", EIGHT_PROPERTIES)
def test_property_holds_from_reset(prop, tmp_path):
    ok, log = prove_eight(prop, tmp_path)
    assert ok, log[-3000:]
    assert "PASS" in log


def test_covers_reached(tmp_path):
    """A run done, a record cut by a step limit of 2 or more, a decayed threshold, a stalled record."""
    ok, log = prove_eight(list(EIGHT_PROPERTIES), tmp_path, mode="cover", depth=20)
    assert ok, log[-3000:]
    assert log.count("Reached cover statement") >= 4, log[-3000:]


@pytest.mark.parametrize("prop", EIGHT_PROPERTIES)
def test_broken_variant_refuted(prop, tmp_path):
    ok, log = prove_eight(prop, tmp_path, broken=True)
    assert not ok, log[-3000:]
    assert any(f.startswith(prop + ":") for f in failed_asserts(log)), failed_asserts(log)


def test_every_mutation_is_some_property_s_default():
    assert set(EIGHT_DEFAULT_MUTATION) == set(EIGHT_PROPERTIES)
    assert set(EIGHT_DEFAULT_MUTATION.values()) == set(MUTATIONS)


def test_unknown_names_are_refused():
    with pytest.raises(ValueError, match="unknown property"):
        EightHarness(["nonsense"])
    with pytest.raises(ValueError, match="unknown mutation"):
        EightHarness(["ring"], mutation="nonsense")
