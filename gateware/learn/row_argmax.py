"""The maximum of a Q-table row and its argmax (docs/spec.md section 9.2 step 1 and step 5)."""

from amaranth.hdl import Module, Mux, Signal, signed
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from qaccel.actions import action_set


class RowArgmax(wiring.Component):
    """``max`` and ``argmax`` of one row of ``n_actions`` signed values; purely combinational.

    A tree of comparisons: each node keeps its left (lower-coded) operand
    unless the right one is strictly greater, so the lowest code wins a tie,
    as docs/spec.md section 6 requires. Depth log2(n_actions) comparators.

    Parameters
    ----------
    n_actions : int
        4 or 8.
    q_bits : int
        W, the width of each value.

    Members
    -------
    row : ``In(ArrayLayout(signed(W), n_actions))``
        The row, element ``c`` the value of action code ``c``.
    max : ``Out(signed(W))``
        The largest value.
    argmax : ``Out(A)``
        The lowest action code holding it.
    """

    def __init__(self, n_actions, q_bits):
        self.actions = action_set(n_actions)
        self.q_bits = q_bits
        super().__init__({
            "row": In(data.ArrayLayout(signed(q_bits), n_actions)),
            "max": Out(signed(q_bits)),
            "argmax": Out(self.actions.bits),
        })

    def elaborate(self, platform):
        m = Module()
        a_bits = self.actions.bits
        level = [(self.row[c], c) for c in range(self.actions.n)]  # (value, code as int or Value)
        depth = 0
        while len(level) > 1:
            nxt = []
            for i in range(0, len(level), 2):
                (lv, lc), (rv, rc) = level[i], level[i + 1]
                right = Signal(name=f"right_{depth}_{i // 2}")
                v = Signal(signed(self.q_bits), name=f"max_{depth}_{i // 2}")
                c = Signal(a_bits, name=f"arg_{depth}_{i // 2}")
                m.d.comb += [right.eq(rv > lv), v.eq(Mux(right, rv, lv)), c.eq(Mux(right, rc, lc))]
                nxt.append((v, c))
            level = nxt
            depth += 1
        m.d.comb += [self.max.eq(level[0][0]), self.argmax.eq(level[0][1])]
        return m
