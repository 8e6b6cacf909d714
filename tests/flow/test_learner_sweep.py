# amaranth: UnusedElaboratable=no
"""``qaccel flow --sweep``'s pipelined learner rows (qaccel.flow.learner_sweep): the macro stand-ins keep
the learner's logic (side 8 with and without the Q table's stand-in: the logic outside the memory block
agrees, the stand-in is a small fraction of the flip-flop table), a 256x256 point synthesises with both
memories as stand-ins and its macros are the SRAM model's, the default learner's Verilog is unchanged,
the table has one row per side and metrics.json holds the points (run_sweep's section: tests/flow/test_flow.py,
test_sweep_learner_rows_flip_flops_and_macro).
Synthesis only (OSU018, OpenSTA); no tool is skipped when missing (as in CI)."""

import hashlib
import json
from dataclasses import asdict

import pytest
from amaranth.back import verilog

from gateware.learn.pipelined import PipelinedLearner
from gateware.learn.stand_ins import stand_in_block
from qaccel.errors import UserError
from qaccel.flow import learner_sweep as ls
from qaccel.flow.learn import PIPELINED_TOP
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize
from qaccel.synth.sram_macro import learner_memories, totals

#: sha256 of ``verilog.convert(PipelinedLearner(4, 4, 4, 16), name="top", emit_src=False)`` computed from
#: gateware/learn/pipelined.py and table_ram.py as they were before the stand-ins were added (commit
#: d31eabc, Amaranth of the project's venv); the stand-in change must not move it.
ORIGINAL_4X4_SHA256 = "bc85c1813c307c8d4bea25b7827d0882bd15fa78a83025c4ee48012e4097fb48"


def _verilog(**kw):
    return verilog.convert(PipelinedLearner(4, 4, 4, 16, **kw), name="top", emit_src=False)


def test_default_verilog_is_unchanged():
    text = _verilog()
    assert hashlib.sha256(text.encode()).hexdigest() == ORIGINAL_4X4_SHA256
    assert _verilog(stand_ins=frozenset()) == text
    five = dict(stages=5, trace=False, episode_bits=16, step_bits=16)
    assert _verilog(stand_ins=frozenset(), **five) == _verilog(**five)
    standin = _verilog(stand_ins={"q_ram", "env_sram"})
    assert "stand_in" in standin and "stand_in" not in text and standin != text


def test_bad_stand_ins_and_sides_are_refused():
    with pytest.raises(ValueError, match="stand_ins: expected a set of q_ram, env_sram"):
        PipelinedLearner(4, 4, 4, 16, stand_ins={"policy"})
    with pytest.raises(UserError, match=r"sides \[4, 300\]: expected 1 to 100 whole numbers 2..256"):
        ls.learner_sweep("build/never", sides=(4, 300))
    with pytest.raises(UserError, match="learner sweep lag: the pipelined learner runs lag 0 or 3 or 5, not 4"):
        ls.learner_sweep("build/never", sides=(4,), lag=4)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The learner sweep of sides 8 (the Q table a stand-in, the map in flip-flops) and 256 (both
    stand-ins), one after the other: (folder, points)."""
    out = tmp_path_factory.mktemp("lsweep")
    return out, ls.learner_sweep(out, sides=(8, 256))


def _synth(out, side):
    return json.loads((out / f"{side}x{side}_4" / "synth.json").read_text())


def test_the_q_stand_in_keeps_the_learners_logic(swept, tmp_path):
    """Side 8 synthesised with the real Q table (4,096 bits of flip-flops) and with its stand-in: the
    cells outside the q_ram block agree within 3 %, and the stand-in's storage is under a tenth of the
    real table's block."""
    out, (p8, _) = swept
    assert p8.stand_ins == ["q_ram"]
    real = synthesize(PipelinedLearner(8, 8, 4, ls.Q_BITS, episode_bits=ls.COUNTER_BITS, step_bits=ls.COUNTER_BITS,
                                       trace=False), PIPELINED_TOP, tmp_path / "real",
                      generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
    standin = _synth(out, 8)["asic"]
    outside_real = real.asic.total_um2 - real.asic.blocks["q_ram"].area_incl_submodules_um2
    outside_standin = standin["total_um2"] - standin["blocks"]["q_ram"]["area_incl_submodules_um2"]
    assert outside_standin == pytest.approx(outside_real, rel=0.03)
    storage = standin["blocks"][stand_in_block("q_ram")]["area_um2"]
    assert storage == p8.stand_in_um2 and 0 < storage < 0.1 * real.asic.blocks["q_ram"].area_um2
    # the logic area keeps the forward register (in q_ram, outside its stand-in) and the map's flip-flops
    assert p8.logic_um2 == pytest.approx(standin["total_um2"] - storage)
    assert p8.ff_memory_um2 == standin["blocks"]["env_sram"]["area_incl_submodules_um2"] > 0


def test_a_256x256_point_synthesises_with_the_models_macros(swept):
    out, (_, p) = swept
    mems = learner_memories(256, 256, 4, 16)
    tot = totals(mems)
    assert p.states == 65536 and p.stand_ins == ["q_ram", "env_sram"] and all(x.macro for x in mems)
    assert p.macro_um2 == tot.area_um2 and p.macro_count == tot.count == 1024 + 128
    assert p.macro_clock_mhz == tot.fmax_mhz and p.clock_mhz == min(p.fmax_mhz, tot.fmax_mhz)
    assert p.updates_per_second == p.clock_mhz * 1e6 and p.bram_updates_per_second == p.fmax_mhz * 1e6
    rep = _synth(out, 256)
    blocks = rep["asic"]["blocks"]
    cut = sum(blocks[stand_in_block(b)]["area_um2"] for b in ("q_ram", "env_sram"))
    assert p.stand_in_um2 == pytest.approx(cut) and p.logic_um2 == pytest.approx(rep["asic"]["total_um2"] - cut)
    assert p.ff_memory_um2 == 0 and p.fmax_mhz == rep["timing"]["fmax_mhz"] > 0
    assert p.logic_um2 < 1e6          # the logic of 65,536 states is under a mm² (the table 4 Mbit of macros)
    # every address bit reaches the stand-ins: the stand-in keeps a register per row bit and read bit
    for block, width in (("q_ram", 64), ("env_sram", 2)):
        assert blocks[stand_in_block(block)]["flip_flops"] == 2 * width


def test_the_files_have_a_row_per_side(swept):
    out, points = swept
    md = (out / "learner_sweep.md").read_text()
    rows = [line for line in md.splitlines() if line.startswith(("| 64 | 8x8 |", "| 65,536 | 256x256 |"))]
    assert len(rows) == 2 and md.startswith("# The pipelined learner, 64 to 65,536 states")
    table = ls.table_md(points).splitlines()
    assert len(table) == 2 + 2 and table[2] == rows[0]
    assert "QTAccel (Meng et al., IPDPSW 2020)" in md and "reported in the issue, not reproduced here" in md
    assert json.loads((out / "learner_sweep.json").read_text()) == [asdict(p) for p in points]
    m = json.loads((out / "metrics.json").read_text())
    assert m["qaccel__lsweep__points"] == 2
    assert m["qaccel__lsweep__point__1__states"] == 65536
    assert m["qaccel__lsweep__point__1__macro__area"] == pytest.approx(points[1].macro_um2)
    assert m["qaccel__lsweep__point__0__fmax__mhz"] == points[0].fmax_mhz
    assert m["qaccel__lsweep__point__1__updates_per_second"] == pytest.approx(points[1].updates_per_second)
    assert m["units"]["qaccel__lsweep__point__1__logic__area"] == "um^2"

