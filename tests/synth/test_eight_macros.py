"""The eight-learner top's memories as GF180MCU SRAM macros (qaccel/synth/sram_macro.py ``eight_memories``,
qaccel/report/sram.py, docs/sram.md): its eight Q banks and environment(s) worked by hand and against the
real top's memories, the banks' one block counted once, the docs' table, and a real ``qaccel synth --learn
--agents 8`` whose report and metrics keep the macros apart from the cell area."""

import json
from dataclasses import asdict

import pytest
from amaranth.hdl import Fragment, Shape

from qaccel.backends.amaranth.eight import build as build_eight
from qaccel.cli import main
from qaccel.learnconfig import LearnConfig
from qaccel.maps import load_map, parse_map
from qaccel.report import sram as sram_report
from qaccel.report.metrics import METRICS
from qaccel.synth import sram_macro as sm

from test_sram_macro import A64, A512, ROOT, _fake_synthesis

#: The metrics the eight top's section adds, all new names.
EIGHT_NAMES = {f"qaccel__eight__{n}" for n in ("macro__area", "macro__count", "macro__fmax__mhz", "macro__read__ns",
                                               "macro__read__pj", "macro__write__pj", "memory__area",
                                               "ff_memory__area", "logic__area")}


def _elaborated(text, name):
    """The eight-learner top (W = 16, 4 actions) for the map ``text`` ("thesis4x4" or a map's text, named
    ``name``), elaborated (its banks and environments built)."""
    grid = load_map(text) if text == "thesis4x4" else parse_map(text, name)
    top = build_eight(grid, LearnConfig.make(1, 1, grid=grid))
    Fragment.get(top, None)
    return top


def test_the_banks_and_environment_at_thesis4x4_by_hand():
    mems = sm.eight_memories(4, 4, 4, 16)
    # 4x4: 2 row bits + 2 column bits = 16 rows a bank, a row of 4 actions x W 16 = 64 bits
    assert [(x.name, x.block, x.depth, x.width, x.model.ports, x.macro) for x in mems] == (
        [(f"Q bank {k}", "qbanks", 16, 64, "1R1W", False) for k in range(8)]
        + [("environment", "env", 16, 2, "1RW", False)])
    bank = mems[0]
    # 8 slices of the 64x8 macro (804,572 um^2) against 1,024 bits x 240 = 245,760 um^2 of flip-flops
    assert (bank.model.macro_words, bank.model.slices, bank.model.banks) == (64, 8, 1)
    assert bank.model.area_um2 == pytest.approx(8 * A64) and bank.ff_model_um2 == 245_760.0
    assert bank.model.fmax_mhz == pytest.approx(1000 / (2 * 21.4387))     # a read and a write a cycle
    assert mems[-1].model.fmax_mhz == pytest.approx(1000 / 21.4387)
    assert sm.totals(mems).count == 0
    # the real top: eight memories of 16 rows of 64 bits, and a 16-word 2-bit environment
    top = _elaborated("thesis4x4", "thesis4x4")
    assert [(m.depth, Shape.cast(m.shape).width) for m in top.q_banks.memories] == [(16, 64)] * 8
    assert (top.tile_bits, top.with_walls) == (2, False)


def test_a_wall_map_has_the_environments_copy():
    mems = sm.eight_memories(4, 4, 4, 16, tile_bits=3)
    assert [(x.name, x.block, x.depth, x.width, x.model.ports) for x in mems[8:]] == [
        ("environment", "env", 16, 3, "1RW"), ("environment copy (walls)", "env_here", 16, 3, "1RW")]
    assert [x.block for x in sm.eight_memories(4, 4, 4, 16)] == ["qbanks"] * 8 + ["env"]
    top = _elaborated("SFFF\nFWFH\nFFFH\nHFFG\n", "walls4x4")        # the top with walls: 3-bit words
    assert (top.tile_bits, top.with_walls) == (3, True)


def test_32x32_by_hand():
    mems = sm.eight_memories(32, 32, 4, 16)
    bank, env = mems[0], mems[-1]
    # 1,024 x 64 a bank: 8 slices x 2 banks of 512x8 (16 macros, 3,350,404 um^2 < 65,536 x 240 = 15.7 mm^2)
    assert (bank.depth, bank.width, bank.macro, bank.model.macro_words, bank.model.count) == (1024, 64, True, 512, 16)
    # 1,024 x 2: 2 banks of one 512x8 (418,801 um^2 < 2,048 x 240 = 491,520)
    assert (env.depth, env.width, env.macro, env.model.count) == (1024, 2, True, 2)
    t = sm.totals(mems)
    assert (t.memories, t.count) == (9, 8 * 16 + 2)
    assert t.area_um2 == pytest.approx(130 * A512) and t.area_um2 / 1e6 == pytest.approx(27.222, abs=5e-4)
    assert t.fmax_mhz == pytest.approx(1000 / (2 * 23.5606))
    # a whole-word read enables one bank's slices: 8 a Q bank, 1 for the environment, 103.176 pJ each
    assert t.read_pj == pytest.approx((8 * 8 + 1) * 103.176)


def test_the_banks_block_counts_once_and_the_macros_stay_apart():
    # an 8x8 top: each 64 x 64 bank is a macro (8 x 64x8), the 64 x 2 environment stays flip-flops
    syn = _fake_synthesis({"qbanks": (5_000_000.0, 35_000), "env": (30_000.0, 130), "prng": (16_000.0, 32)},
                          7_000_000.0, 150.0)
    sec = sram_report.eight_section(syn, 8, 8, 4, 16)
    assert (sec.cell_um2, sec.memory_cells_um2, sec.kept_cells_um2, sec.logic_um2) == (
        7_000_000.0, 5_030_000.0, 30_000.0, 1_970_000.0)
    m = sram_report.metrics(sec, "qaccel__eight__")
    assert set(m) == EIGHT_NAMES and all(METRICS[n][0] for n in m)
    assert (m["qaccel__eight__macro__count"], m["qaccel__eight__macro__area"]) == (64, pytest.approx(64 * A64))
    assert m["qaccel__eight__macro__fmax__mhz"] == pytest.approx(1000 / (2 * 21.4387))
    assert (m["qaccel__eight__memory__area"], m["qaccel__eight__logic__area"]) == (5_030_000.0, 1_970_000.0)
    text = "\n".join(sram_report.markdown(sec, sram_report.EIGHT_WORDING))
    assert "## Memories as SRAM macros (GF180MCU model)" in text and "Each of the eight Q banks" in text
    assert ("| Q bank 0 | `qbanks` | 64 x 64 | 4,096 | 5,000,000 (35,000 FFs): the block's, its 8 memories | yes |"
            in text)
    assert "| Q bank 7 | `qbanks` | 64 x 64 | 4,096 | in `qbanks` with Q bank 0 | yes |" in text
    assert "the memory blocks (`qbanks`, `env`) 5,030,000 µm²" in text
    assert "cells 2,000,000 µm²" in text and "**64 macros of 6,436,580 µm²**" in text


def test_the_docs_eight_table_is_the_function():
    doc = (ROOT / "docs" / "sram.md").read_text()
    table = sram_report.eight_size_table()
    assert "\n".join(table) in doc
    assert len(table) == 2 + 8
    row = next(r for r in table if r.startswith("| 32x32 | 4 |"))
    assert "| 128 x 512x8 (26.803 mm²) | 2 x 512x8 (0.419 mm²) | 130 | 27.222 | 21.2 |" in row
    assert next(r for r in table if r.startswith("| 4x4 | 4 |")).endswith("| 0 | - | - |")


@pytest.mark.parametrize("text, blocks", [("SF\nHG\n", ("qbanks", "env")), ("SF\nWG\n", ("qbanks", "env", "env_here"))])
def test_synth_eight_reports_the_macros_apart(tmp_path, capsys, text, blocks):
    """The smallest top (2x2, W = 4, as tests/flow/test_eight.py's), without and with walls."""
    (tmp_path / "tiny.txt").write_text(text)
    out = tmp_path / "s"
    assert main(["synth", "--learn", "--agents", "8", "--map", str(tmp_path / "tiny.txt"), "--q-bits", "4",
                 "-o", str(out), "--quiet"]) == 0
    capsys.readouterr()
    report = json.loads((out / "report.json").read_text())
    metrics = json.loads((out / "metrics.json").read_text())
    asic = report["asic"]
    # the cell area is the netlist's cells alone: every block's own cells, summed
    assert metrics["design__instance__area"] == asic["total_um2"] == pytest.approx(
        sum(b["area_um2"] * b["instances"] for b in asic["blocks"].values()))
    memory = sum(asic["blocks"][b]["area_incl_submodules_um2"] * asic["blocks"][b]["instances"] for b in blocks)
    assert asic["blocks"]["qbanks"]["flip_flops"] >= 8 * 4 * 16          # eight banks of 4 rows x 4 actions x W 4
    walls = len(blocks) == 3
    want = sm.totals(sm.eight_memories(2, 2, 4, 4, tile_bits=3 if walls else 2))
    assert {k: metrics[k] for k in EIGHT_NAMES} == {
        "qaccel__eight__macro__area": want.area_um2, "qaccel__eight__macro__count": 0,
        "qaccel__eight__macro__fmax__mhz": None, "qaccel__eight__macro__read__ns": None,
        "qaccel__eight__macro__read__pj": 0.0, "qaccel__eight__macro__write__pj": 0.0,
        "qaccel__eight__memory__area": pytest.approx(memory),
        "qaccel__eight__ff_memory__area": pytest.approx(memory),          # 2x2: every memory stays flip-flops
        "qaccel__eight__logic__area": pytest.approx(asic["total_um2"] - memory)}
    assert metrics["units"]["qaccel__eight__macro__area"] == "um^2"
    macros = json.loads((out / "sram_macros.json").read_text())
    mems = sm.eight_memories(2, 2, 4, 4, tile_bits=3 if walls else 2)
    assert [r["model"] for r in macros["memories"]] == [asdict(x.model) for x in mems]
    # the models' areas are there, and none of them is in the cells
    assert min(r["model"]["area_um2"] for r in macros["memories"]) == pytest.approx(A64)
    md = (out / "report.md").read_text()
    section = md.split("## Memories as SRAM macros (GF180MCU model)", 1)[1].split("\n## ", 1)[0]
    q = asic["blocks"]["qbanks"]
    cells = f"{q['area_incl_submodules_um2']:,.0f} ({q['flip_flops']:,} FFs)"
    assert f"| Q bank 0 | `qbanks` | 4 x 16 | 64 | {cells}: the block's, its 8 memories |" in section
    assert f"the memory blocks ({', '.join(f'`{b}`' for b in blocks)}) {memory:,.0f} µm²" in section
    assert ("| environment copy (walls) | `env_here` | 4 x 3 |" in section) == walls
    assert "No memory of this size is a macro" in section
