"""The hardware address of a cell: ``addr = (a << col_bits) | b``.

Row and column are concatenated rather than multiplied (the thesis addresses
its SRAMs by the (a, b) coordinates directly), so a 5x7 map uses a 3+3-bit
address and a 64-word memory with unused words. Unused environment words hold
an obstacle code and unused policy words 0; the agent never reaches them.
"""

from dataclasses import dataclass


def _bits(n):
    return max(1, (n - 1).bit_length())


@dataclass(frozen=True)
class MemMap:
    """Address geometry of a ``rows`` x ``cols`` grid: ``row_bits``, ``col_bits``, ``depth``."""

    rows: int
    cols: int

    @property
    def row_bits(self):
        return _bits(self.rows)

    @property
    def col_bits(self):
        return _bits(self.cols)

    @property
    def addr_bits(self):
        return self.row_bits + self.col_bits

    @property
    def depth(self):
        return 1 << self.addr_bits

    def address(self, a, b):
        return (a << self.col_bits) | b

    def cell(self, addr):
        """(a, b) of an address, or None for an unused word."""
        a, b = addr >> self.col_bits, addr & ((1 << self.col_bits) - 1)
        return (a, b) if a < self.rows and b < self.cols else None
