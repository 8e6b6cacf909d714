"""Multiplexers written with ``Mux`` only (continuous assignments in Verilog): a balanced tree on a
binary index, an AND-OR on a one-hot one."""

from amaranth.hdl import Cat, Mux


def select(index, values):
    """``values[index]`` as a tree of ``Mux`` on the bits of ``index``, least significant first:
    ceil(log2 len(values)) levels, where a chain of comparisons would take len(values). An index
    beyond the list gives the last value. Written with ``Mux`` only so that the Verilog has no
    ``always @*`` block, which Icarus would not run while its inputs stay constant after power-up
    (see :func:`gateware.blocks.slip.drive_slipped_action`)."""
    values = list(values)
    bit = 0
    while len(values) > 1:
        if len(values) % 2:
            values.append(values[-1])
        values = [Mux(index[bit], values[i + 1], values[i]) for i in range(0, len(values), 2)]
        bit += 1
    return values[0]


def select_onehot(onehot, values):
    """The OR of the ``values[i]`` whose bit ``i`` of ``onehot`` is set: ``values[i]`` when only bit
    ``i`` is set, 0 when none is. An AND-OR, two LUT4 levels for eight values, where the tree on a
    binary index takes three; the decoding to one-hot can be done a stage earlier."""
    out = 0
    for i, value in enumerate(values):
        out = out | Mux(onehot[i], value, 0)
    return out


def onehot(index, n):
    """The ``n``-bit one-hot code of ``index`` (bit ``index`` set; none when ``index >= n``)."""
    return Cat(*(index == code for code in range(n)))
