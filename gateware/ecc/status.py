"""What a top with a memory code reports (docs/spec.md section 10.2): the sticky ``ecc_error``, the
saturating use counters ``ecc_corrected`` and ``ecc_detected``, and the mark of each episode's record."""

from functools import reduce

from amaranth.hdl import Mux, Signal
from amaranth.lib.wiring import Out

#: Width of ``ecc_corrected`` and ``ecc_detected``; they stop at 2**16 - 1.
ECC_COUNT_BITS = 16


def ecc_status_members(ecc):
    """The outputs a top with code ``ecc`` has: none for ``"none"``; else ``ecc_error`` (1),
    ``ecc_corrected`` and ``ecc_detected`` (:data:`ECC_COUNT_BITS`)."""
    if ecc == "none":
        return {}
    return {"ecc_error": Out(1), "ecc_corrected": Out(ECC_COUNT_BITS), "ecc_detected": Out(ECC_COUNT_BITS)}


def _saturating_sum(count, uses):
    top = (1 << ECC_COUNT_BITS) - 1
    total = reduce(lambda x, y: x + y, uses, count)
    return Mux(total > top, top, total)


def drive_ecc_status(m, top, clear, corrected, uncorrectable, registered=False):
    """Drive ``top.ecc_error``, ``top.ecc_corrected``, ``top.ecc_detected`` (registers).

    ``clear`` (an accepted start) zeroes them at the clock edge; otherwise each edge adds the
    number of 1s among the 1-bit values ``corrected`` (uses of a corrected word in this cycle)
    and ``uncorrectable`` (uses of an uncorrectable one) to the counters, saturating, and sets
    ``ecc_error`` if any use was uncorrectable. A counter at 2**16 - 1 stays there.

    ``registered``: the uses are first registered and counted at the next edge, which keeps the
    counters' adders off the path from the memories' read addresses (the inference tops: their
    ``done`` comes two cycles after the last step, so the counts are final by then).
    """
    if registered:
        regs = []
        for i, use in enumerate(list(corrected) + list(uncorrectable)):
            r = Signal(name=f"ecc_use_{i}")
            m.d.sync += r.eq(Mux(clear, 0, use))
            regs.append(r)
        corrected, uncorrectable = regs[:len(corrected)], regs[len(corrected):]
    err = Signal(name="ecc_error_flag")
    ce = Signal(ECC_COUNT_BITS, name="ecc_corrected_count")
    ue = Signal(ECC_COUNT_BITS, name="ecc_detected_count")
    with m.If(clear):
        m.d.sync += [err.eq(0), ce.eq(0), ue.eq(0)]
    with m.Else():
        m.d.sync += [ce.eq(_saturating_sum(ce, corrected)), ue.eq(_saturating_sum(ue, uncorrectable)),
                     err.eq(reduce(lambda x, y: x | y, uncorrectable, err))]
    m.d.comb += [top.ecc_error.eq(err), top.ecc_corrected.eq(ce), top.ecc_detected.eq(ue)]


def drive_episode_mark(m, clear, add, end, next_episode=0):
    """The ``ecc_error`` mark of the record loaded in this cycle: 1 if a use of an uncorrectable word
    (``add``, 1 bit) happened in this cycle or in an earlier cycle of the same episode.

    A register keeps the episode's mark: zeroed by ``clear``; at ``end`` (the cycle the episode's
    record is loaded) it takes ``next_episode`` (what this cycle already adds to the next episode,
    the pipelined top's step from the start); otherwise it takes ``add``. Returns the value for the
    record (combinational).
    """
    mark = Signal(name="ecc_episode_mark")
    with m.If(clear):
        m.d.sync += mark.eq(0)
    with m.Elif(end):
        m.d.sync += mark.eq(next_episode)
    with m.Else():
        m.d.sync += mark.eq(mark | add)
    return mark | add
