"""PLL settings for the boards' clocks: the iCE40 ``SB_PLL40`` and the ECP5 ``EHXPLLL``.

The searches are those of the vendors' open calculators, ``icepll`` (IceStorm) and
``ecppll`` (Project Trellis), which the YoWASP packages ship as ``yowasp-icepll`` and
``yowasp-ecppll``; the tests check that both give the same dividers. Frequencies
are in Hz here (the tools take MHz).
"""

import math
from dataclasses import dataclass

from ..errors import UserError

MHZ = 1e6


@dataclass(frozen=True)
class Ice40Pll:
    """``SB_PLL40_PAD`` in SIMPLE feedback: out = in * (DIVF + 1) / ((DIVR + 1) * 2^DIVQ)."""

    in_hz: float
    out_hz: float
    divr: int
    divf: int
    divq: int
    filter_range: int
    family = "ice40"

    @property
    def vco_hz(self):
        return self.in_hz / (self.divr + 1) * (self.divf + 1)


@dataclass(frozen=True)
class Ecp5Pll:
    """``EHXPLLL`` with CLKOP fed back: out = in * CLKFB_DIV / CLKI_DIV, VCO = out * CLKOP_DIV."""

    in_hz: float
    out_hz: float
    clki_div: int
    clkfb_div: int
    clkop_div: int
    family = "ecp5"

    @property
    def vco_hz(self):
        return self.out_hz * self.clkop_div

    @property
    def clkop_cphase(self):
        return (self.clkop_div - 1) // 2


@dataclass(frozen=True)
class ClockDivider:
    """The accelerator's clock divided from the board's in the fabric, for clocks below the iCE40 PLL's
    least (16 MHz): out = in / ``n``, a counter's output (high for ``n // 2`` of its ``n`` cycles) that
    nextpnr puts on a global buffer (:class:`gateware.link.board.BoardTop`)."""

    in_hz: float
    out_hz: float
    n: int
    family = "divider"


def clock_divider(in_hz, want_hz):
    """The :class:`ClockDivider` of the fastest clock ``in_hz / n`` (n >= 2) not above ``want_hz``."""
    n = max(2, math.ceil(in_hz / want_hz - 1e-9))
    return ClockDivider(in_hz, in_hz / n, n)


def _filter_range(pfd_mhz):
    for limit, value in ((17, 1), (26, 2), (44, 3), (66, 4), (101, 5)):
        if pfd_mhz < limit:
            return value
    return 6


#: SB_PLL40 limits (iCE40 sysCLOCK PLL, as icepll): output, PFD and VCO frequencies in MHz.
ICE40_OUT_MHZ = (16, 275)


def ice40_pll(in_hz, want_hz):
    """The iCE40 PLL setting whose output is nearest ``want_hz`` (icepll's search and tie rule)."""
    fin, want = in_hz / MHZ, want_hz / MHZ
    if not ICE40_OUT_MHZ[0] <= want <= ICE40_OUT_MHZ[1]:
        raise UserError(f"--clock-mhz {want:g}: the iCE40 PLL makes {ICE40_OUT_MHZ[0]} to {ICE40_OUT_MHZ[1]} MHz "
                        f"(the board clock {fin:g} MHz needs no PLL: give --clock-mhz {fin:g}, or less for it "
                        "divided in the fabric)")
    best = None
    for divr in range(16):
        pfd = fin / (divr + 1)
        if not 10 <= pfd <= 133:
            continue
        for divf in range(128):
            vco = pfd * (divf + 1)
            if not 533 <= vco <= 1066:
                continue
            for divq in range(1, 7):
                out = vco / 2 ** divq
                if best is None or abs(out - want) < abs(best[0] - want):
                    best = (out, divr, divf, divq, _filter_range(pfd))
    if best is None:
        raise UserError(f"no iCE40 PLL setting makes {want:g} MHz from {fin:g} MHz")
    out, divr, divf, divq, fr = best
    return Ice40Pll(in_hz, out * MHZ, divr, divf, divq, fr)


#: EHXPLLL limits (as ecppll), MHz.
ECP5_OUT_MHZ = (10, 400)


def ecp5_pll(in_hz, want_hz):
    """The ECP5 PLL setting whose output is nearest ``want_hz`` (ecppll's search: nearest output,
    then the VCO nearest 600 MHz)."""
    fin, want = in_hz / MHZ, want_hz / MHZ
    if not ECP5_OUT_MHZ[0] <= want <= ECP5_OUT_MHZ[1]:
        raise UserError(f"--clock-mhz {want:g}: the ECP5 PLL makes {ECP5_OUT_MHZ[0]} to {ECP5_OUT_MHZ[1]} MHz")
    best = None
    for clki in range(1, 129):
        pfd = fin / clki
        if not 3.125 <= pfd <= 400:
            continue
        for clkfb in range(1, 81):
            for clkop in range(1, 129):
                vco = pfd * clkfb * clkop
                if not 400 <= vco <= 800:
                    continue
                out = vco / clkop
                key = (abs(out - want), abs(vco - 600))
                if best is None or key < best[0]:
                    best = (key, out, clki, clkfb, clkop)
    if best is None:
        raise UserError(f"no ECP5 PLL setting makes {want:g} MHz from {fin:g} MHz")
    _, out, clki, clkfb, clkop = best
    return Ecp5Pll(in_hz, out * MHZ, clki, clkfb, clkop)
