"""The eight-learner top's Q banks in FPGA block RAM (docs/spec.md section 9.7, gateware/blocks/banks.py).

Yosys's own FPGA synthesis up to its memory mapping (:func:`qaccel.synth.fpga.memory_libmap_only`, the
flow's pre-synthesis attributes, no place and route; seconds) must put each of the eight banks
(``qbanks.bank0`` .. ``qbanks.bank7``, one read port and one write port each) in block RAM -- iCE40 EBR
(``SB_RAM40_4K``), ECP5 ``DP16KD`` -- with no soft logic of Yosys's own around it (the iCE40's "init
value" of the output register is the EBR's, as for every block RAM read there) and never in flip-flops.
The block counts are the geometry's, worked by hand. (The one memory of eight banks the top had before,
read on two ports, was copied per read port with read-first and transparency logic around each copy.)
"""

import numpy as np

from qaccel.backends.amaranth.eight import build
from qaccel.learnconfig import LearnConfig
from qaccel.maps import random_map
from qaccel.synth.fpga import memory_libmap_only

TOP = "eight"
BANKS = [f"{TOP}.qbanks.bank{k}" for k in range(8)]
#: Yosys's two ECP5 block RAM mappings (true dual port 1024 x 18, pseudo dual port 512 x 36): both DP16KD cells
ECP5_BRAM = {"$__DP16KD_", "$__PDPW16KD_"}


def mapped(device, n, tmp_path):
    """The memory check of the eight-learner top of a random n x n map (W = 16, 4 actions) on ``device``:
    (memory -> what it was mapped to, cells)."""
    grid = random_map(n, n, np.random.default_rng(1), 0.1)
    cfg = LearnConfig.make(10, 100, grid=grid)
    assert (cfg.q_bits, cfg.n_actions) == (16, 4)
    check = memory_libmap_only(build(grid, cfg), TOP, str(tmp_path), device)
    for bank in BANKS:
        extra = set(check.emulation.get(bank, ["not mapped"])) - {"init value"}
        assert not extra, (bank, extra)
    assert not [t for t in check.cells if t.startswith("$mem")]          # no memory left for flip-flops
    return {m.memory: m.mapped_to for m in check.memories}, check.cells


def test_ice40_4x4_banks_and_environment_in_ebr(tmp_path):
    """4 x 4: 16 addresses a bank. An EBR is 4 kbit, at most 16 bits wide (256 x 16, ... 2048 x 2); a
    bank's rows are 4 x 16 = 64 bits, written an entry at a time (a bit mask, so the 16-bit mode): 64 / 16
    = 4 EBR side by side, 16 <= 256 deep; 8 banks, 32. The environment, 16 x 2 bits: 1. 33 in all (more
    than an UP5K's 30: a place and route would refuse it; this check stops before)."""
    where, cells = mapped("ice40-up5k", 4, tmp_path)
    assert where == {**{bank: "$__ICE40_RAM4K_" for bank in BANKS}, f"{TOP}.env.mem": "$__ICE40_RAM4K_"}
    assert cells.get("SB_RAM40_4K") == 8 * 4 + 1


def test_ecp5_16x16_banks_in_dp16kd(tmp_path):
    """16 x 16: 256 addresses a bank. A DP16KD is 18 kbit, 512 x 36 read and written on separate ports:
    a bank, 256 x 64 bits, takes ceil(64 / 36) = 2 side by side (256 <= 512 deep); 8 banks, 16 DP16KD.
    The environment, 256 x 2 bits, is Yosys's choice on the ECP5, LUT RAM (TRELLIS_DPR16X4, 16 x 4:
    256 / 16 = 16 of them), as for the pipelined learner's small environment."""
    where, cells = mapped("ecp5-25k", 16, tmp_path)
    assert set(where) == {*BANKS, f"{TOP}.env.mem"}
    assert {where[bank] for bank in BANKS} <= ECP5_BRAM, where
    assert cells.get("DP16KD") == 8 * 2 and cells.get("TRELLIS_DPR16X4") == 16

