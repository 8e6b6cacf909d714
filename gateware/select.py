"""A balanced multiplexer tree, written with ``Mux`` only (continuous assignments in Verilog)."""

from amaranth.hdl import Mux


def select(index, values):
    """``values[index]`` as a tree of ``Mux`` on the bits of ``index``, least significant first:
    ceil(log2 len(values)) levels, where a chain of comparisons would take len(values). An index
    beyond the list gives the last value. Written with ``Mux`` only so that the Verilog has no
    ``always @*`` block, which Icarus would not run while its inputs stay constant after power-up
    (see :func:`gateware.slip.drive_slipped_action`)."""
    values = list(values)
    bit = 0
    while len(values) > 1:
        if len(values) % 2:
            values.append(values[-1])
        values = [Mux(index[bit], values[i + 1], values[i]) for i in range(0, len(values), 2)]
        bit += 1
    return values[0]
