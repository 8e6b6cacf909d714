# amaranth: UnusedElaboratable=no
"""The gateware codes (gateware.ecc.code) against the software twin (qaccel.ecc, itself checked in
tests/test_ecc.py), exhaustively over the flip patterns: for every data width a memory word can
have, every single-bit flip of the stored word is corrected (secded) or detected (parity), every
double-bit flip is detected (secded); for the small widths over every data value too."""

import itertools

import numpy as np
import pytest
from amaranth.hdl import Module
from amaranth.sim import Simulator

from gateware.ecc.code import EccDecoder, EccEncoder
from qaccel import ecc

#: The widths where r changes (1, 4|5, 11|12, 26|27), the default words (env 2, policy 16/17,
#: learner policy 18/19, Q entry 16) and the widest (A + V = 3 + 32).
WIDTHS = [1, 2, 3, 4, 5, 11, 12, 16, 17, 18, 19, 26, 27, 35]


def run_codec(mode, k, cases):
    """``cases``: (data, flip mask) pairs; returns the (encoded word, data, corrected, uncorrectable)
    the gateware gives for each: the encoder's word, then the decoder on that word XOR the mask."""
    m = Module()
    m.submodules.enc = enc = EccEncoder(mode, k)
    m.submodules.dec = dec = EccDecoder(mode, k)
    sim = Simulator(m)
    out = []

    async def bench(ctx):
        for data, flips in cases:
            ctx.set(enc.data, data)
            word = ctx.get(enc.word)
            ctx.set(dec.word, word ^ flips)
            out.append((word, ctx.get(dec.data), ctx.get(dec.corrected), ctx.get(dec.uncorrectable)))
    sim.add_testbench(bench)
    sim.run()
    return out


def data_values(k):
    if k <= 5:
        return list(range(1 << k))
    rng = np.random.default_rng(k)
    return sorted({0, (1 << k) - 1, *(int(x) & ((1 << k) - 1) for x in rng.integers(0, 1 << 62, size=3))})


@pytest.mark.parametrize("mode", ["parity", "secded"])
@pytest.mark.parametrize("k", WIDTHS)
def test_gateware_codec_equals_the_twin_on_every_single_and_double_flip(mode, k):
    n = ecc.stored_bits(mode, k)
    flips = [0] + [1 << i for i in range(n)] + [1 << i | 1 << j for i, j in itertools.combinations(range(n), 2)]
    cases = [(d, f) for d in data_values(k) for f in flips]
    got = run_codec(mode, k, cases)
    verdicts = {ecc.OK: (0, 0), ecc.CORRECTED: (1, 0), ecc.UNCORRECTABLE: (0, 1)}
    for (d, f), (word, data, corrected, uncorrectable) in zip(cases, got):
        assert word == ecc.encode(mode, k, d)
        want, verdict = ecc.decode(mode, k, word ^ f)
        assert (data, corrected, uncorrectable) == (want, *verdicts[verdict]), (d, f)
        ones = bin(f).count("1")
        if mode == "secded":                         # the guarantee itself, not only the twin's word
            assert (corrected, uncorrectable) == [(0, 0), (1, 0), (0, 1)][ones]
            if ones < 2:
                assert data == d
        else:
            assert uncorrectable == ones % 2 and data == (word ^ f) & ((1 << k) - 1)


def test_mode_none_has_no_codec():
    with pytest.raises(ValueError):
        EccEncoder("none", 4)
    with pytest.raises(ValueError):
        EccDecoder("none", 4)
