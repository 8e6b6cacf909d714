"""Random ties in the pipelined learner (docs/spec.md 9.9 and 11.3): the greedy choice of each
candidate step from a :class:`~gateware.learn.tie_break.TieBreak` of its row.

The row is the one the candidate's argmax sees: the landing row as the table RAM's ``rd.data`` gives
it (the forward patch applied), the episode's first row from the start row register (or the RAM at
the run's start). The bootstrap value and the row's maximum stay the argmax's: a tie changes which
maximal action is taken, never the maximum.
"""

from amaranth.hdl import Cat

from gateware.learn.tie_break import TieBreak


def add_tie_break(m, prefix, k, n_actions, q_bits):
    """Add a :class:`TieBreak` for ``n_actions`` values of ``q_bits`` bits to ``m`` as
    ``<prefix>tie_break`` and to the candidate's blocks ``k`` (``k.tie``)."""
    k.tie = TieBreak(n_actions, q_bits)
    m.submodules[prefix + "tie_break"] = k.tie


def tie_choice(m, k, row, r):
    """The greedy choice of the candidate ``k`` with random ties: ``(code, one-hot)`` of the j-th
    maximal action of ``row`` (its patched row, a Value) for the PRNG draw ``r`` (section 11.3)."""
    m.d.comb += [k.tie.row.eq(row), k.tie.r.eq(r)]
    choice = k.tie.choice
    return choice, Cat(*[choice == j for j in range(k.tie.actions.n)])
