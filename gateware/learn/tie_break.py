"""TieBreak: the greedy action of a Q row with ties broken by the PRNG (docs/spec.md section 11.3)."""

from amaranth.hdl import Cat, Module, Signal, signed
from amaranth.lib import data, wiring
from amaranth.lib.wiring import In, Out

from qaccel.actions import action_set

from gateware.learn.row_argmax import RowArgmax


class TieBreak(wiring.Component):
    """The j-th of the k maximal actions of a row, in code order (from 0), with
    j = (((r >> 16) & 7) * k) >> 3 (:func:`qaccel.prng.tie_index`); purely combinational.

    With k = 1 it is the one maximal action, so it equals the lowest-code argmax whenever the maximum
    is unique. The logic: the row's maximum (a :class:`~gateware.learn.row_argmax.RowArgmax` tree),
    n_actions equality tests against it, the count k and the prefix counts of the tied actions, a
    3-bit by 4-bit product, and a one-hot select of the action whose prefix count is j (j < k, so
    exactly one tied action matches).

    Parameters
    ----------
    n_actions : int
        4 or 8.
    q_bits : int
        W, the width of each value.

    Members
    -------
    row : ``In(ArrayLayout(signed(W), n_actions))``
        The Q row, element ``c`` the value of action code ``c``.
    r : ``In(32)``
        The step's PRNG draw (its new state); only bits 16..18 are used.
    choice : ``Out(A)``
        The chosen action code.
    max : ``Out(signed(W))``
        The row's maximum.
    """

    def __init__(self, n_actions, q_bits):
        self.actions = action_set(n_actions)
        self.q_bits = q_bits
        super().__init__({
            "row": In(data.ArrayLayout(signed(q_bits), n_actions)),
            "r": In(32),
            "choice": Out(self.actions.bits),
            "max": Out(signed(q_bits)),
        })

    def elaborate(self, platform):
        m = Module()
        n, a_bits = self.actions.n, self.actions.bits
        m.submodules.row_max = rmax = RowArgmax(n, self.q_bits)
        m.d.comb += [rmax.row.eq(self.row), self.max.eq(rmax.max)]
        count_bits = n.bit_length()                        # k <= n
        tied = Signal(n)
        m.d.comb += tied.eq(Cat(*(self.row[c] == rmax.max for c in range(n))))
        prefix = []                                        # prefix[c]: tied actions below c
        acc = Signal(count_bits, name="prefix_0")
        m.d.comb += acc.eq(0)
        for c in range(n):
            prefix.append(acc)
            nxt = Signal(count_bits, name=f"prefix_{c + 1}")
            m.d.comb += nxt.eq(acc + tied[c])
            acc = nxt
        k = acc
        j = Signal(count_bits)
        m.d.comb += j.eq((self.r[16:19] * k) >> 3)
        hit = Signal(n)
        m.d.comb += hit.eq(Cat(*(tied[c] & (prefix[c] == j) for c in range(n))))
        choice = 0
        for c in range(1, n):                               # exactly one bit of hit is set
            choice = choice | (hit[c].replicate(a_bits) & c)
        m.d.comb += self.choice.eq(choice)
        return m
