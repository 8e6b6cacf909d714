"""The software codes of docs/spec.md section 10.1 (qaccel.ecc), against hand-worked words and the
defining properties of the codes: every single flip corrected (secded) or detected (parity),
every double flip detected (secded), the minimum distance of the code found by brute force."""

import itertools

import numpy as np
import pytest

from qaccel import ecc
from qaccel.errors import FieldError

#: Every data width a memory word can have: env 2, policy A + V (V 1..32), Q entries W (2..32),
#: learner policy A + W; 1..35 covers them all.
WIDTHS = range(1, 36)


def data_values(k, rng):
    vals = {0, (1 << k) - 1, int("10" * k, 2) & ((1 << k) - 1)}
    vals.update(int(x) for x in rng.integers(0, 1 << min(k, 62), size=6))
    return sorted(v & ((1 << k) - 1) for v in vals)


def test_hand_worked_words():
    # k = 4: Hamming(7,4) with an overall bit. Data bits at positions 3, 5, 6, 7.
    assert ecc.hamming_positions(4) == [3, 5, 6, 7]
    assert ecc.hamming_positions(11) == [3, 5, 6, 7, 9, 10, 11, 12, 13, 14, 15]
    # 0b1011: c0 = d0^d1^d3 = 1, c1 = d0^d2^d3 = 0, c2 = d1^d2^d3 = 0; 3 + 1 ones: P = 0.
    assert ecc.encode("secded", 4, 0b1011) == 0b0_001_1011
    assert ecc.encode("parity", 4, 0b1011) == 0b1_1011
    assert ecc.encode("parity", 4, 0b1001) == 0b0_1001
    assert ecc.encode("none", 4, 0b1011) == 0b1011
    # A tile code (k = 2): d0 at 3, d1 at 5; c0 = d0^d1, c1 = d0, c2 = d1.
    assert ecc.encode("secded", 2, 0b11) == 0b0_110_11    # checks 0b110; four ones: P = 0
    assert ecc.decode("secded", 4, 0b0_001_1011 ^ 1 << 2) == (0b1011, ecc.CORRECTED)
    assert ecc.decode("secded", 4, 0b0_001_1011 ^ 0b11) == (0b1000, ecc.UNCORRECTABLE)


@pytest.mark.parametrize("k,check", [(1, 3), (2, 4), (4, 4), (5, 5), (11, 5), (12, 6), (16, 6), (17, 6),
                                     (26, 6), (27, 7), (35, 7)])
def test_check_bits(k, check):
    assert ecc.check_bits("secded", k) == check
    assert ecc.check_bits("parity", k) == 1 and ecc.check_bits("none", k) == 0
    r = check - 1
    assert 2 ** r >= k + r + 1 and 2 ** (r - 1) < k + r    # the smallest such r


@pytest.mark.parametrize("k", WIDTHS)
def test_secded_corrects_every_single_and_detects_every_double_flip(k):
    n = ecc.stored_bits("secded", k)
    for d in data_values(k, np.random.default_rng(k)):
        w = ecc.encode("secded", k, d)
        assert w & ((1 << k) - 1) == d                 # systematic: data in the low bits
        assert ecc.decode("secded", k, w) == (d, ecc.OK)
        for i in range(n):
            assert ecc.decode("secded", k, w ^ 1 << i) == (d, ecc.CORRECTED), (d, i)
        for i, j in itertools.combinations(range(n), 2):
            got, verdict = ecc.decode("secded", k, w ^ 1 << i ^ 1 << j)
            assert verdict == ecc.UNCORRECTABLE, (d, i, j)
            assert got == (w ^ 1 << i ^ 1 << j) & ((1 << k) - 1)   # the data bits as read


@pytest.mark.parametrize("k", WIDTHS)
def test_parity_detects_every_odd_flip_and_misses_even_ones(k):
    n = k + 1
    for d in data_values(k, np.random.default_rng(k)):
        w = ecc.encode("parity", k, d)
        assert ecc.decode("parity", k, w) == (d, ecc.OK)
        for i in range(n):
            assert ecc.decode("parity", k, w ^ 1 << i) == ((w ^ 1 << i) & ((1 << k) - 1), ecc.UNCORRECTABLE)
        for i, j in itertools.combinations(range(n), 2):
            assert ecc.decode("parity", k, w ^ 1 << i ^ 1 << j)[1] == ecc.OK


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5, 6, 8])
def test_minimum_distance_by_brute_force(k):
    """An extended Hamming code has distance 4, a parity code 2: over all pairs of codewords."""
    for mode, dist in (("secded", 4), ("parity", 2)):
        words = [ecc.encode(mode, k, d) for d in range(1 << k)]
        assert len(set(words)) == 1 << k
        assert min(bin(a ^ b).count("1") for a, b in itertools.combinations(words, 2)) == dist


@pytest.mark.parametrize("k", [2, 3, 4, 5])
def test_every_stored_word_is_classified_like_its_nearest_codeword(k):
    """Exhaustive over all 2^n stored words: distance 0 -> ok, 1 -> corrected to that codeword, else
    uncorrectable (an extended Hamming code decodes to the unique codeword within distance 1)."""
    n = ecc.stored_bits("secded", k)
    code = {ecc.encode("secded", k, d): d for d in range(1 << k)}
    for w in range(1 << n):
        near = [(bin(w ^ c).count("1"), d) for c, d in code.items()]
        best = min(near)[0]
        got = ecc.decode("secded", k, w)
        if best == 0:
            assert got[1] == ecc.OK
        elif best == 1:
            assert got == (next(d for dist, d in near if dist == 1), ecc.CORRECTED)
        else:
            assert got[1] == ecc.UNCORRECTABLE, w


def test_bad_mode_names_the_field():
    with pytest.raises(FieldError, match="ecc 'hamming': expected one of none, parity, secded"):
        ecc.check_mode("hamming")
    with pytest.raises(ValueError):
        ecc.encode("secded", 4, 16)
