"""The memory codes of docs/spec.md section 10.1 in gateware: an encoder and a decoder per word width.

The Hamming positions come from :func:`qaccel.ecc.hamming_positions`, the software twin the
tools encode memory contents with and the fault campaign judges flipped words with.
"""

from amaranth.hdl import Cat, Module, Signal
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out

from qaccel import ecc as code


def _parity(bits):
    out = bits[0]
    for b in bits[1:]:
        out = out ^ b
    return out


def _hamming_checks(k, data):
    """The r Hamming check bits of the k-bit value ``data`` (bit j: the data bits at positions with bit j set)."""
    pos = code.hamming_positions(k)
    return [_parity([data[i] for i, p in enumerate(pos) if p >> j & 1]) for j in range(code.hamming_bits(k))]


class EccEncoder(wiring.Component):
    """The stored word of a data word (combinational).

    Parameters
    ----------
    mode : str
        ``"parity"`` or ``"secded"`` (:data:`qaccel.ecc.MODES`; ``"none"`` needs no encoder).
    k : int
        Data bits.

    Members
    -------
    data : ``In(k)``
    word : ``Out(k + c)``
        ``data`` in the low k bits, the c check bits above (:func:`qaccel.ecc.encode`).
    """

    def __init__(self, mode, k):
        if mode == "none":
            raise ValueError("EccEncoder: mode none has no check bits")
        self.mode, self.k = code.check_mode(mode), k
        super().__init__({"data": In(k), "word": Out(code.stored_bits(mode, k))})

    def elaborate(self, platform):
        m = Module()
        d = self.data
        if self.mode == "parity":
            m.d.comb += self.word.eq(Cat(d, d.xor()))
        else:
            inner = Cat(d, *_hamming_checks(self.k, d))
            m.d.comb += self.word.eq(Cat(inner, inner.xor()))
        return m


class EccDecoder(wiring.Component):
    """The data a read delivers from a stored word, and the code's verdict (combinational).

    Parameters
    ----------
    mode, k : as for :class:`EccEncoder`.

    Members
    -------
    word : ``In(k + c)``
        The stored word as read.
    data : ``Out(k)``
        Its data bits; under ``secded`` with the one flipped data bit flipped back.
    corrected : ``Out(1)``
        ``secded`` only: exactly one stored bit was flipped (and is corrected in ``data``).
    uncorrectable : ``Out(1)``
        The code sees an error it cannot correct: an odd number of flips under ``parity``; two
        flips, or a syndrome naming no bit, under ``secded``. ``data`` is then the bits as read.
    """

    def __init__(self, mode, k):
        if mode == "none":
            raise ValueError("EccDecoder: mode none has no check bits")
        self.mode, self.k = code.check_mode(mode), k
        super().__init__({"word": In(code.stored_bits(mode, k)), "data": Out(k),
                          "corrected": Out(1), "uncorrectable": Out(1)})

    def elaborate(self, platform):
        m = Module()
        k, w = self.k, self.word
        raw = w[:k]
        overall = w.xor()
        if self.mode == "parity":
            m.d.comb += [self.data.eq(raw), self.uncorrectable.eq(overall)]
            return m
        r = code.hamming_bits(k)
        syndrome = Signal(r)
        m.d.comb += syndrome.eq(w[k:k + r] ^ Cat(*_hamming_checks(k, raw)))
        fix = Cat(*(overall & (syndrome == p) for p in code.hamming_positions(k)))
        single = syndrome <= k + r     # 0: the overall bit; 1..k+r: a check or a data bit
        m.d.comb += [
            self.data.eq(raw ^ fix),
            self.corrected.eq(overall & single),
            self.uncorrectable.eq(Cat(overall & ~single, ~overall & (syndrome != 0)).any()),
        ]
        return m
