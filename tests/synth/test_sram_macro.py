"""The GF180MCU SRAM macro model (qaccel/synth/sram_macro.py, docs/sram.md): the published figures it
reads, tilings and clock limits worked by hand from the datasheets' numbers, the rule that makes a
memory a macro, refusals, the docs' tables, and a real ``qaccel synth --learn --learner pipelined``
whose report keeps the macros apart from the cell area."""

import json
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path
from types import SimpleNamespace

import pytest

from qaccel.flow.sweep import macro_um2_per_bit
from qaccel.report import sram as sram_report
from qaccel.synth import sram_macro as sm

ROOT = Path(__file__).resolve().parents[2]

#: Copied by hand from the datasheets (cells/<macro>/specs/ at commit 9c41192): area (6_Physical_Dimensions),
#: 1.8 V typical Tcyc, clock to Q high and low (5_AC_Characteristics3), AC read and write uW at 1 MHz
#: (4_Power_Consumption3).
DATASHEET = {64: (100571.5568, 21.4387, 15.2892, 16.1808, 84.3399, 92.043),
             128: (116118.5168, 21.8315, 15.606, 16.5192, 88.7733, 96.498),
             256: (147212.4368, 22.4703, 16.1892, 17.106, 93.51, 102.006),
             512: (209400.2768, 23.5606, 17.2992, 18.2016, 103.176, 112.563)}
A64, A128, A256, A512 = (DATASHEET[w][0] for w in (64, 128, 256, 512))


def test_the_macros_at_the_1v8_typical_corner_are_the_datasheets_figures():
    ms = sm.macros()
    assert [m.words for m in ms] == [64, 128, 256, 512] and {m.bits for m in ms} == {8}
    for m in ms:
        area, tcyc, tah, tal, read, write = DATASHEET[m.words]
        assert m.name == f"gf180mcu_fd_ip_sram__sram{m.words}x8m8wm1"
        assert (m.area_um2, m.tcyc_ns, m.clock_to_q_ns, m.read_pj, m.write_pj) == (area, tcyc, max(tah, tal), read, write)
        assert m.corner == "tt_025C_1v80" and all(f.startswith(f"cells/{m.name}/specs/") for f in m.files)
        assert m.files[1].endswith("5_AC_Characteristics3.csv") and m.files[2].endswith("4_Power_Consumption3.csv")
    # the other corners are kept for reference: 64x8 at 5.0 V typical, Tcyc 5.7473 ns, 770.85 uW a read
    fast = sm.macros("tt_025C_5v00")[0]
    assert (fast.tcyc_ns, fast.read_pj) == (5.7473, 770.85)
    data = json.loads(sm.DATA_FILE.read_text())
    assert data["source"]["commit"] == "9c411928870ce15226228fa52ddb6ecc0ea4ffbe"
    assert "9c411928870ce15226228fa52ddb6ecc0ea4ffbe" in sm.source()


@pytest.mark.parametrize("depth, width, words, slices, banks, area", [
    (16, 64, 64, 8, 1, 8 * A64),      # thesis4x4's Q table: 8 slices of the 64x8 macro, 48 words unused
    (512, 8, 512, 1, 1, A512),        # exactly one 512x8 (4 x 128x8 = 464,474 and 2 x 256x8 = 294,425 cost more)
    # 513 x 8: 9 x 64x8 = 905,144; 5 x 128x8 = 580,593; 3 x 256x8 = 441,637; 2 x 512x8 = 418,801
    (513, 8, 512, 1, 2, 2 * A512),
    # 100 x 9: 2 slices; 2 x 2 x 64x8 = 402,286 against 2 x 1 x 128x8 = 232,237 (and 294,425, 418,801)
    (100, 9, 128, 2, 1, 2 * A128),
    (256, 16, 256, 2, 1, 2 * A256),   # 294,425 against 2 x 512x8 = 418,801, 4 x 128x8 = 464,474
    (1, 1, 64, 1, 1, A64),
    (65536, 64, 512, 8, 128, 1024 * A512),   # a 256x256 grid's Q table: 4 Mbit
])
def test_tiling_is_the_cheapest_by_hand(depth, width, words, slices, banks, area):
    m = sm.tile(depth, width)
    assert (m.macro, m.macro_words, m.slices, m.banks, m.count) == (
        f"gf180mcu_fd_ip_sram__sram{words}x8m8wm1", words, slices, banks, slices * banks)
    assert m.area_um2 == pytest.approx(area, rel=1e-12)
    assert (m.depth, m.width, m.bits, m.ports, m.corner) == (depth, width, depth * width, "1R1W", "tt_025C_1v80")


def test_clock_limit_latency_and_energy_by_hand():
    m = sm.tile(16, 64)                                   # 8 x 64x8: Tcyc 21.4387 ns
    assert m.fmax_mhz == pytest.approx(1000 / (2 * 21.4387))   # double pumped: 23.32 MHz
    assert sm.tile(16, 64, "1RW").fmax_mhz == pytest.approx(1000 / 21.4387)
    assert m.read_ns == 16.1808                           # clock to Q low, later than high (15.2892)
    assert (m.read_pj, m.write_pj) == (pytest.approx(8 * 84.3399), pytest.approx(8 * 92.043))
    big = sm.tile(513, 8)                                 # 2 banks of 512x8: one bank's one slice a word
    assert (big.fmax_mhz, big.read_pj, big.write_pj) == (pytest.approx(1000 / (2 * 23.5606)), 103.176, 112.563)


@pytest.mark.parametrize("depth, width", [(0, 8), (16, 0), (-1, 8), (16, 1.5), (True, 8), ("16", 8)])
def test_bad_sizes_are_refused(depth, width):
    with pytest.raises(ValueError, match="depth|width"):
        sm.tile(depth, width)


def test_bad_ports_and_corners_are_refused():
    with pytest.raises(ValueError, match="ports '2RW'"):
        sm.tile(16, 8, "2RW")
    with pytest.raises(ValueError, match="corner 'tt_025C_9v99'"):
        sm.tile(16, 8, corner="tt_025C_9v99")
    with pytest.raises(ValueError, match="rows 0"):
        sm.learner_memories(0, 4, 4, 16)


def test_a_memory_is_a_macro_only_below_the_flip_flops_area_per_bit():
    assert sm.FF_UM2_PER_BIT == 240.0
    assert not sm.is_macro(sm.tile(16, 64))    # 804,572 um^2 against 1,024 x 240 = 245,760
    assert sm.is_macro(sm.tile(64, 64))        # 804,572 against 4,096 x 240 = 983,040
    assert sm.is_macro(sm.tile(64, 7))         # 100,572 against 448 x 240 = 107,520
    assert not sm.is_macro(sm.tile(64, 6))     # 100,572 against 384 x 240 = 92,160
    assert not sm.is_macro(sm.tile(256, 2))    # 147,212 against 122,880: a 16x16 environment stays flip-flops
    assert sm.is_macro(sm.tile(512, 2))        # 209,400 against 245,760


def test_the_flip_flop_figure_is_the_sweeps_from_the_liberty():
    assert macro_um2_per_bit() == sm.FF_UM2_PER_BIT


def test_the_learners_memories_without_synthesis():
    q, env = sm.learner_memories(4, 4, 4, 16)
    assert (q.name, q.block, q.depth, q.width, q.macro) == ("Q table", "q_ram", 16, 64, False)
    assert (env.name, env.block, env.depth, env.width, env.macro) == ("environment", "env_sram", 16, 2, False)
    assert q.model == sm.tile(16, 64, "1R1W") and q.ff_model_um2 == 1024 * 240.0
    assert env.model == sm.tile(16, 2, "1RW")       # the environment is only read while the learner runs
    assert env.model.fmax_mhz == pytest.approx(1000 / 21.4387)
    q, env = sm.learner_memories(5, 7, 8, 16, tile_bits=3)    # the memory map rounds 5x7 up to 8x8: 64 words
    assert (q.depth, q.width, q.macro, env.width, env.macro) == (64, 128, True, 3, False)
    t = sm.totals([q, env])
    assert (t.memories, t.count, t.area_um2) == (1, 16, pytest.approx(16 * A64))
    assert (t.fmax_mhz, t.read_ns, t.read_pj) == (q.model.fmax_mhz, 16.1808, pytest.approx(16 * 84.3399))
    none = sm.totals(sm.learner_memories(4, 4, 4, 16))
    assert (none.count, none.area_um2, none.fmax_mhz, none.read_ns, none.read_pj) == (0, 0.0, None, None, 0.0)


def _fake_synthesis(blocks, total, fmax):
    """A SynthReport's parts macro_section reads: per-block areas, the total, OpenSTA's Fmax."""
    asic = SimpleNamespace(total_um2=total, blocks={name: SimpleNamespace(area_incl_submodules_um2=area, instances=1,
                                                                           flip_flops=ffs)
                                                    for name, (area, ffs) in blocks.items()})
    return SimpleNamespace(asic=asic, timing=SimpleNamespace(fmax_mhz=fmax))


def test_the_section_keeps_the_macros_apart_from_the_cells():
    # an 8x8 learner: the 64 x 64 Q table is a macro (8 x 64x8), the 64 x 2 environment stays flip-flops
    syn = _fake_synthesis({"q_ram": (1_000_000.0, 4228), "env_sram": (30_000.0, 130), "prng": (16_000.0, 32)},
                          2_000_000.0, 150.0)
    sec = sram_report.macro_section(syn, 8, 8, 4, 16)
    m = sram_report.metrics(sec)
    assert m == {"qaccel__plearn__macro__area": pytest.approx(8 * A64), "qaccel__plearn__macro__count": 8,
                 "qaccel__plearn__macro__fmax__mhz": pytest.approx(1000 / (2 * 21.4387)),
                 "qaccel__plearn__macro__read__ns": 16.1808,
                 "qaccel__plearn__macro__read__pj": pytest.approx(8 * 84.3399),
                 "qaccel__plearn__macro__write__pj": pytest.approx(8 * 92.043),
                 "qaccel__plearn__memory__area": 1_030_000.0, "qaccel__plearn__ff_memory__area": 30_000.0,
                 "qaccel__plearn__logic__area": 970_000.0}
    assert sec.cell_um2 == 2_000_000.0          # the cell area is the netlist's, the macros not in it
    assert sec.read_fits                        # 16.18 + 6.67 ns within 2 x 21.44 ns
    text = "\n".join(sram_report.markdown(sec))
    assert "## Memories as SRAM macros (GF180MCU model)" in text
    assert "| Q table | `q_ram` | 64 x 64 | 4,096 | 1,000,000 (4,228 FFs) | yes |" in text
    assert ("| environment | `env_sram` | 64 x 2 | 128 | 30,000 (130 FFs) | no: flip-flops (30,720 µm² at 240/bit) | "
            "1 x `gf180mcu_fd_ip_sram__sram64x8m8wm1` (1 x 1: slices x banks) | 100,572 | 46.6 |") in text
    assert "**8 macros of 804,572 µm²**" in text and "**23.3 MHz**" in text and "fits in" in text
    slow = sram_report.macro_section(_fake_synthesis({"q_ram": (1e6, 1), "env_sram": (3e4, 1)}, 2e6, 30.0),
                                     8, 8, 4, 16)
    assert slow.read_fits is False              # 16.18 + 33.3 ns exceed 42.9 ns
    assert "exceeds" in "\n".join(sram_report.markdown(slow))


def test_the_docs_tables_are_the_functions():
    doc = (ROOT / "docs" / "sram.md").read_text()
    assert "\n".join(sram_report.macro_table()) in doc
    assert "\n".join(sram_report.size_table()) in doc
    table = sram_report.size_table()
    # a 256x256 grid with 4 actions: 1,024 macros for the Q table, 128 for the environment, 241.229 mm^2
    row = next(r for r in table if r.startswith("| 256x256 | 4 |"))
    assert "| 1,152 | 241.229 | 21.2 |" in row
    assert (1024 + 128) * A512 / 1e6 == pytest.approx(241.229, abs=5e-4)
    assert len(table) == 2 + len(sram_report.DOC_SIZES) == 16


def test_synth_learn_pipelined_reports_the_macros_apart(tmp_path):
    out = tmp_path / "synth"
    res = subprocess.run([sys.executable, "-m", "qaccel.cli", "synth", "--learn", "--learner", "pipelined",
                          "--map", "thesis4x4", "-o", str(out), "--quiet"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    report = json.loads((out / "report.json").read_text())
    blocks = report["asic"]["blocks"]
    # the cell area is the netlist's alone
    assert metrics["design__instance__area"] == report["asic"]["total_um2"]
    memory = sum(blocks[b]["area_incl_submodules_um2"] * blocks[b]["instances"] for b in ("q_ram", "env_sram"))
    assert memory > 0.3 * report["asic"]["total_um2"]
    want = sm.totals(sm.learner_memories(4, 4, 4, 16))
    assert {k: metrics[k] for k in metrics if k.startswith("qaccel__plearn__")} == {
        "qaccel__plearn__macro__area": want.area_um2, "qaccel__plearn__macro__count": want.count,
        "qaccel__plearn__macro__fmax__mhz": want.fmax_mhz, "qaccel__plearn__macro__read__ns": want.read_ns,
        "qaccel__plearn__macro__read__pj": want.read_pj, "qaccel__plearn__macro__write__pj": want.write_pj,
        "qaccel__plearn__memory__area": pytest.approx(memory),
        "qaccel__plearn__ff_memory__area": pytest.approx(memory),      # thesis4x4: both stay flip-flops
        "qaccel__plearn__logic__area": pytest.approx(report["asic"]["total_um2"] - memory)}
    assert metrics["units"]["qaccel__plearn__macro__area"] == "um^2"
    macros = json.loads((out / "sram_macros.json").read_text())
    q, env = sm.learner_memories(4, 4, 4, 16)
    assert [r["model"] for r in macros["memories"]] == [asdict(q.model), asdict(env.model)]
    text = (out / "report.md").read_text()
    section = text.split("## Memories as SRAM macros (GF180MCU model)", 1)[1].split("\n## ", 1)[0]
    q_cells = blocks["q_ram"]["area_incl_submodules_um2"]
    assert f"| Q table | `q_ram` | 16 x 64 | 1,024 | {q_cells:,.0f} (" in section
    assert "| environment | `env_sram` | 16 x 2 | 32 |" in section
    assert "804,572" in section and "No memory of this size is a macro" in section
