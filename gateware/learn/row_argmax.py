"""The maximum of a Q-table row and its argmax (docs/spec.md section 9.2 step 1 and step 5)."""

from amaranth.hdl import Cat, Module, Mux, Signal, signed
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
    parallel : bool
        The one-level form above (default False: the tree).
    forward : bool
        With ``parallel``: the row is a block RAM's output before its forward patch (the inputs
        ``fw_value`` and ``fw_hit``, :class:`gateware.learn.table_ram.TableRAM`): entry c is
        ``fw_value`` where ``fw_hit[c]`` (at most one bit set). Each pair is then compared three ways
        at once (raw-raw, forwarded-raw, raw-forwarded) and ``fw_hit`` picks the comparison, so the
        patch multiplexer is not in front of the comparators.

    Members
    -------
    row : ``In(ArrayLayout(signed(W), n_actions))``
        The row, element ``c`` the value of action code ``c``.
    max : ``Out(signed(W))``
        The largest value.
    argmax : ``Out(A)``
        The lowest action code holding it.
    onehot : ``Out(n_actions)``, only with ``parallel``
        Bit c set for that code (the winners, before they are encoded).
    """

    def __init__(self, n_actions, q_bits, parallel=False, forward=False):
        self.actions = action_set(n_actions)
        self.q_bits = q_bits
        self.parallel = bool(parallel or forward)
        self.forward = bool(forward)
        members = {
            "row": In(data.ArrayLayout(signed(q_bits), n_actions)),
            "max": Out(signed(q_bits)),
            "argmax": Out(self.actions.bits),
        }
        if self.forward:
            members.update(fw_value=In(signed(q_bits)), fw_hit=In(n_actions))
        if self.parallel:
            members["onehot"] = Out(n_actions)
        super().__init__(members)

    def elaborate(self, platform):
        if self.parallel:
            return self._parallel()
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

    def _parallel(self):
        m = Module()
        n, row = self.actions.n, self.row
        if self.forward:
            values = [Mux(self.fw_hit[c], self.fw_value, row[c]) for c in range(n)]
        else:
            values = [row[c] for c in range(n)]

        def beats(c, d):
            """value c > value d (d < c) or >= (d > c): c is not beaten by d."""
            def cmp(x, y):
                return x > y if d < c else x >= y
            if not self.forward:
                return cmp(row[c], row[d])
            hit = self.fw_hit
            return Mux(hit[c], cmp(self.fw_value, row[d]), Mux(hit[d], cmp(row[c], self.fw_value), cmp(row[c], row[d])))

        wins = []
        for c in range(n):
            win = Signal(name=f"wins_{c}")
            m.d.comb += win.eq(Cat(*[beats(c, d) for d in range(n) if d != c]).all())
            wins.append(win)
        code, value = 0, 0
        for c in range(n):         # exactly one wins: OR of the winner's fields
            code = code | Mux(wins[c], c, 0)
            value = value | Mux(wins[c], values[c], 0)
        m.d.comb += [self.argmax.eq(code), self.max.eq(value), self.onehot.eq(Cat(*wins))]
        return m
