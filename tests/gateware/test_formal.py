# amaranth: UnusedElaboratable=no
"""Formal proofs of the accelerator top (gateware/formal.py, docs/formal.md) with yowasp-sby.

Every property is proven by k-induction on small instances, and every
deliberately broken design is refuted with a trace from reset. Nothing here
is skipped when a tool is missing: :func:`gateware.formal.prove` raises
:class:`~gateware.formal.FormalError` and the test fails.
"""

import pytest

from gateware import formal
from gateware.formal import (DEFAULT_CONFIG, DEFAULT_MUTATION, MUTATIONS, PROPERTIES, FormalConfig,
                             FormalError, failed_asserts, prove)

pytestmark = pytest.mark.formal

#: Instances every property is proven at: the default (3x5, 4 actions, 3-bit
#: counters) and a tall grid with 8 actions (diagonal bumps) and 4-bit counters.
CONFIGS = {
    "3x5_a4_c3": DEFAULT_CONFIG,
    "5x3_a8_c4": FormalConfig(rows=5, cols=3, n_actions=8, value_bits=2, episode_bits=4, step_bits=4),
}


def _check_pass(ok, log):
    assert ok, log[-4000:]
    assert "successful proof by k-induction" in log, log[-4000:]


@pytest.mark.parametrize("config", CONFIGS.values(), ids=CONFIGS.keys())
@pytest.mark.parametrize("prop", PROPERTIES)
def test_property_proven(prop, config, tmp_path):
    _check_pass(*prove(prop, tmp_path, config=config, depth=formal.PROVE_DEPTH))


def test_all_properties_at_thesis_counter_width(tmp_path):
    """All six together on a 7x5 grid, 8 actions, V = 8 and the thesis's 8-bit counters."""
    config = FormalConfig(rows=7, cols=5, n_actions=8, value_bits=8, episode_bits=8, step_bits=8)
    _check_pass(*prove(PROPERTIES, tmp_path, config=config))


@pytest.mark.parametrize("config", CONFIGS.values(), ids=CONFIGS.keys())
def test_covers_reached(config, tmp_path):
    """Non-vacuity: a situation each property is about is reachable from reset under the assumptions."""
    ok, log = prove(PROPERTIES, tmp_path, config=config, mode="cover", depth=12)
    assert ok, log[-4000:]
    assert log.count("Reached cover statement") == len(PROPERTIES), log[-4000:]


@pytest.mark.parametrize("mutation", MUTATIONS)
def test_broken_variant_refuted(mutation, tmp_path):
    prop = MUTATIONS[mutation][0]
    ok, log = prove(prop, tmp_path, broken=mutation)
    assert not ok, log[-4000:]
    assert "DONE (FAIL" in log and "BMC failed!" in log, log[-4000:]
    # Helpers are off for broken designs: what fails is the property itself.
    failed = failed_asserts(log)
    assert failed and all(f.startswith(prop + ":") for f in failed), failed


@pytest.mark.parametrize("prop", PROPERTIES)
def test_broken_true_uses_the_default_mutation(prop, tmp_path):
    """``broken=True`` is the property's default broken variant (on the 8-action instance)."""
    assert MUTATIONS[DEFAULT_MUTATION[prop]][0] == prop
    ok, log = prove(prop, tmp_path, broken=True, config=CONFIGS["5x3_a8_c4"])
    assert not ok and "DONE (FAIL" in log, log[-4000:]
    assert DEFAULT_MUTATION[prop] in log


def test_letters_and_errors(tmp_path, monkeypatch):
    assert formal.ALIASES["a"] == "position" and formal.ALIASES["f"] == "prng_nonzero"
    with pytest.raises(ValueError, match="unknown property"):
        prove("g", tmp_path)
    with pytest.raises(ValueError, match="unknown mutation"):
        prove("a", tmp_path, broken="nonsense")
    # A missing tool is an error, never a silent pass or skip.
    monkeypatch.setattr(formal.shutil, "which", lambda name: None)
    with pytest.raises(FormalError, match="yowasp-sby"):
        prove("a", tmp_path)


def test_unmutated_harness_uses_the_real_blocks():
    from amaranth.hdl import Fragment
    from gateware.coord_unit import CoordUnit
    from gateware.prng import PRNG
    h = formal.FormalHarness(PROPERTIES)
    Fragment.get(h, None)
    assert type(h.dut.blocks["coord_unit"]) is CoordUnit and type(h.dut.blocks["prng"]) is PRNG
    h = formal.FormalHarness(["a"], mutation="no_bump")
    Fragment.get(h, None)
    assert type(h.dut.blocks["coord_unit"]) is formal._NoBumpCoordUnit
