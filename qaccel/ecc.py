"""The memory codes of docs/spec.md section 10.1, in software: the twin of :mod:`gateware.ecc.code`.

A contract module: the gateware takes its Hamming positions from :func:`hamming_positions`
(so the hardware and this twin cannot disagree on the matrix), the tools encode memory
contents with :func:`encode`, and the fault campaign (:mod:`qaccel.runs.faults`) asks
:func:`decode` what the code makes of a flipped word.

A word of ``k`` data bits is stored as ``k + check_bits(mode, k)`` bits: the data in the
low ``k`` bits, the check bits above them.

- ``none``: no check bits.
- ``parity``: one check bit, the XOR of the data bits.
- ``secded``: ``r`` Hamming check bits (the smallest ``r`` with ``2**r >= k + r + 1``) and an
  overall parity bit. Data bit ``i`` has the Hamming position ``hamming_positions(k)[i]``
  (3, 5, 6, 7, 9, ...: the integers >= 3 that are not powers of two); check bit ``j`` is the
  XOR of the data bits whose position has bit ``j`` set; the overall bit, the XOR of all the
  other stored bits.
"""

from .errors import FieldError

#: The codes, in the order of the ``--ecc`` choices.
MODES = ("none", "parity", "secded")

#: The outcomes of a fault campaign's run (docs/spec.md section 10.4), in the order of the tables.
OUTCOMES = ("masked", "corrected", "detected", "silent")

#: What a read makes of a stored word (:func:`decode`).
OK, CORRECTED, UNCORRECTABLE = "ok", "corrected", "uncorrectable"


def check_mode(mode, field="ecc"):
    """``mode`` if it is one of :data:`MODES`; else :class:`~qaccel.errors.FieldError` naming ``field``."""
    if mode not in MODES:
        raise FieldError(field, mode, f"one of {', '.join(MODES)}")
    return mode


def hamming_bits(k):
    """r: the smallest number of Hamming check bits for ``k`` data bits (2**r >= k + r + 1)."""
    r = 1
    while (1 << r) < k + r + 1:
        r += 1
    return r


def check_bits(mode, k):
    """c: the check bits a ``k``-bit word gets under ``mode`` (0, 1, or r + 1)."""
    check_mode(mode)
    if k < 1:
        raise ValueError(f"a word of {k} data bits")
    return {"none": 0, "parity": 1, "secded": hamming_bits(k) + 1}[mode]


def stored_bits(mode, k):
    """The width of the stored word: k + c."""
    return k + check_bits(mode, k)


def hamming_positions(k):
    """The Hamming position (1-based, in the code of length k + r) of each data bit 0..k-1."""
    out, p = [], 3
    while len(out) < k:
        if p & (p - 1):          # not a power of two
            out.append(p)
        p += 1
    return out


def _xor_bits(x):
    return bin(x).count("1") & 1


def hamming_checks(k, data):
    """The r Hamming check bits of ``data`` as an integer (bit j = check bit j)."""
    pos = hamming_positions(k)
    c = 0
    for j in range(hamming_bits(k)):
        bit = 0
        for i, p in enumerate(pos):
            if p >> j & 1:
                bit ^= data >> i & 1
        c |= bit << j
    return c


def encode(mode, k, data):
    """The stored word of the ``k``-bit ``data`` under ``mode``."""
    c = check_bits(mode, k)
    data = int(data)
    if not 0 <= data < 1 << k:
        raise ValueError(f"data {data:#x} does not fit {k} bits")
    if c == 0:
        return data
    if mode == "parity":
        return data | _xor_bits(data) << k
    r = c - 1
    word = data | hamming_checks(k, data) << k
    return word | _xor_bits(word) << (k + r)


def decode(mode, k, word):
    """``(data, verdict)`` of a stored word: the data bits the read delivers (corrected where the
    code corrects) and :data:`OK`, :data:`CORRECTED` or :data:`UNCORRECTABLE` (docs/spec.md 10.1)."""
    n = stored_bits(mode, k)
    word = int(word)
    if not 0 <= word < 1 << n:
        raise ValueError(f"stored word {word:#x} does not fit {n} bits")
    data = word & ((1 << k) - 1)
    if mode == "none":
        return data, OK
    if mode == "parity":
        return data, UNCORRECTABLE if _xor_bits(word) else OK
    r = n - k - 1
    syndrome = (word >> k & ((1 << r) - 1)) ^ hamming_checks(k, data)
    overall = _xor_bits(word)
    if not overall:
        return data, OK if syndrome == 0 else UNCORRECTABLE
    pos = hamming_positions(k)
    if syndrome in pos:
        return data ^ (1 << pos.index(syndrome)), CORRECTED
    if syndrome == 0 or not syndrome & (syndrome - 1):   # the overall bit, or a check bit
        return data, CORRECTED
    return data, UNCORRECTABLE
