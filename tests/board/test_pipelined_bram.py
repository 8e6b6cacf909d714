"""The pipelined learner's memories in FPGA block RAM (docs/spec.md section 9.9).

Yosys's own FPGA synthesis, run up to and including its memory mapping
(:func:`qaccel.synth.fpga.memory_libmap_only`: ``synth_ice40`` / ``synth_ecp5 -run :map_ffram``, the
flow's pre-synthesis attributes, no place and route; seconds) must put the Q table (``q_ram``) and
the environment (``env_sram``) in block RAM -- iCE40 EBR (``SB_RAM40_4K``), ECP5 ``DP16KD`` -- and
never fall back to flip-flops. The block counts are the geometry's, worked by hand in each case. A
control (a memory read asynchronously, which no block RAM can hold) shows that a fall-back to
flip-flops is seen. ``bench/pipelined_fpga.py`` measures the whole flow (LUTs, Fmax).
"""

import numpy as np
import pytest
from amaranth.hdl import Module
from amaranth.lib import memory, wiring
from amaranth.lib.wiring import In, Out

from qaccel.backends.amaranth.pipelined_learner import build_pipelined
from qaccel.learnconfig import LearnConfig
from qaccel.maps import random_map
from qaccel.synth.fpga import memory_libmap_only

TOP = "plearner"
#: Yosys's two ECP5 block RAM mappings (true dual port 1024 x 18, pseudo dual port 512 x 36): both DP16KD cells
ECP5_BRAM = {"$__DP16KD_", "$__PDPW16KD_"}


def mapped(device, n, tmp_path):
    """The memory check of the learner of a random n x n map (W = 16, 4 actions) on ``device``."""
    grid = random_map(n, n, np.random.default_rng(1), 0.1)
    cfg = LearnConfig.make(10, 100, grid=grid)
    assert (cfg.q_bits, cfg.n_actions) == (16, 4)
    check = memory_libmap_only(build_pipelined(grid, cfg), TOP, str(tmp_path), device)
    # the Q table's own forward register is its write-first logic: Yosys must add no read-first or
    # transparency emulation of its own beside the block RAM (the iCE40's "init value" of the output
    # register is the EBR's, as for every block RAM read there)
    extra = set(check.emulation.get(f"{TOP}.q_ram.mem", [])) - {"init value"}
    assert not extra, extra
    return {m.memory: m.mapped_to for m in check.memories}, check.cells


def test_ice40_8x8_q_table_and_environment_in_ebr(tmp_path):
    """8 x 8: 64 addresses. An EBR is 4 kbit, at most 16 bits wide (256 x 16, ... 2048 x 2); the Q
    table's rows are 4 x 16 = 64 bits, written an entry at a time (a bit mask, so the 16-bit mode):
    64 / 16 = 4 EBR side by side, 64 <= 256 deep. The environment, 64 x 2 bits: 1 EBR. 5 in all."""
    where, cells = mapped("ice40-up5k", 8, tmp_path)
    assert where == {f"{TOP}.q_ram.mem": "$__ICE40_RAM4K_", f"{TOP}.env_sram.mem": "$__ICE40_RAM4K_"}
    assert cells.get("SB_RAM40_4K") == 4 + 1
    assert not [t for t in cells if t.startswith("$mem")]          # no memory left for flip-flops


def test_ecp5_32x32_q_table_and_environment_in_dp16kd(tmp_path):
    """32 x 32: 1,024 addresses. A DP16KD is 18 kbit (1024 x 18 or, read and written on separate
    ports, 512 x 36): the Q table, 1,024 x 64 bits, takes 4 (ceil(64 / 18) = 4 at 1024 x 18, or
    2 x 2 at 512 x 36); the environment, 1,024 x 2 bits, 1. 5 in all, and no LUT RAM."""
    where, cells = mapped("ecp5-25k", 32, tmp_path)
    assert set(where) == {f"{TOP}.q_ram.mem", f"{TOP}.env_sram.mem"}
    assert set(where.values()) <= ECP5_BRAM, where
    assert cells.get("DP16KD") == 4 + 1 and "TRELLIS_DPR16X4" not in cells
    assert not [t for t in cells if t.startswith("$mem")]


def test_ecp5_8x8_q_table_in_dp16kd_environment_not_in_flip_flops(tmp_path):
    """8 x 8 on the ECP5: the Q table (64 x 64 bits) in 2 DP16KD (512 x 36, two side by side); the
    128-bit environment is Yosys's choice, LUT RAM (TRELLIS_DPR16X4, 16 x 4: 64 words x 2 bits in 4)
    -- the flow forces block RAM on the iCE40 only -- but never flip-flops."""
    where, cells = mapped("ecp5-25k", 8, tmp_path)
    assert where[f"{TOP}.q_ram.mem"] in ECP5_BRAM
    assert where[f"{TOP}.env_sram.mem"] != "flip-flops"
    assert cells.get("DP16KD") == 2 and cells.get("TRELLIS_DPR16X4") == 4
    assert not [t for t in cells if t.startswith("$mem")]


class AsyncRead(wiring.Component):
    """The control: 256 x 16 bits read asynchronously (no block RAM reads so)."""

    def __init__(self):
        super().__init__({"raddr": In(8), "waddr": In(8), "wdata": In(16), "we": In(1), "rdata": Out(16)})

    def elaborate(self, platform):
        m = Module()
        m.submodules.mem = mem = memory.Memory(shape=16, depth=256, init=[])
        rd, wr = mem.read_port(domain="comb"), mem.write_port()
        m.d.comb += [rd.addr.eq(self.raddr), self.rdata.eq(rd.data),
                     wr.addr.eq(self.waddr), wr.data.eq(self.wdata), wr.en.eq(self.we)]
        return m


@pytest.mark.parametrize("device", ["ice40-up5k", "ecp5-25k"])
def test_a_fall_back_is_seen(tmp_path, device):
    check = memory_libmap_only(AsyncRead(), "ctl", str(tmp_path), device)
    where = {m.memory: m.mapped_to for m in check.memories}
    if device == "ice40-up5k":      # no LUT RAM: flip-flops, and the memory is still a $mem_v2 for them
        assert where == {"ctl.mem": "flip-flops"} and check.cells.get("$mem_v2") == 1
        assert "SB_RAM40_4K" not in check.cells
    else:                           # LUT RAM (asynchronous read), not block RAM
        assert "DPR16X4" in where["ctl.mem"] and "DP16KD" not in check.cells


@pytest.mark.parametrize("n,ebr", [(8, 1), (128, 8)])
def test_ice40_single_port_q_table_in_spram(n, ebr, tmp_path):
    """The single-port form (docs/spec.md 9.9) with ``synth_ice40 -spram``, as ``board build`` runs it
    for a table beyond the EBR: the Q table (``q_ram.spram``, its initial contents dropped by the flow's
    pre-synthesis commands) in SPRAM, 16,384 x 16 bits each: a 64-bit row is 4 side by side, at 8x8
    (64 rows) as at 128x128 (16,384 rows, all of them); the environment stays in EBR, 64 x 2 bits in 1
    and 16,384 x 2 bits in 16,384 / 2,048 = 8."""
    grid = random_map(n, n, np.random.default_rng(1), 0.1)
    cfg = LearnConfig.make(10, 100, grid=grid)
    check = memory_libmap_only(build_pipelined(grid, cfg, single_port=True), TOP, str(tmp_path), "ice40-up5k",
                               synth_opts="-spram")
    where = {m.memory: m.mapped_to for m in check.memories}
    assert where == {f"{TOP}.q_ram.spram": "$__ICE40_SPRAM_", f"{TOP}.env_sram.mem": "$__ICE40_RAM4K_"}
    assert check.cells.get("SB_SPRAM256KA") == 4 and check.cells.get("SB_RAM40_4K") == ebr
    assert not [t for t in check.cells if t.startswith("$mem")]
