"""The first difference of a hardware backend's run from the model's, as a sentence (docs/spec.md
section 8: a command or the flow names it and exits 1): records (:func:`first_difference`), a
learning run (:func:`first_learn_difference`), an eight-learner job (:func:`first_agents_difference`)."""


def first_difference(got, want):
    """A sentence naming the first record where ``got`` differs from ``want``, or None."""
    for i, (g, w) in enumerate(zip(got, want)):
        if g != w:
            return f"record {i} differs: backend gave {g.as_dict()}, model gives {w.as_dict()}"
    if len(got) != len(want):
        return f"backend gave {len(got)} records, model gives {len(want)}"
    return None


def _table_difference(got, want, what):
    """A sentence naming how the integer table ``got`` differs from ``want`` (its shape, then the first
    differing entry in state order), ``what`` naming the table; None when equal."""
    if got is None:
        return f"{what}: the backend gave none"
    gq, wq = [[int(v) for v in row] for row in got], [[int(v) for v in row] for row in want]
    if [len(r) for r in gq] != [len(r) for r in wq]:
        return (f"{what} shape differs: backend gave {len(gq)} rows of {len(gq[0]) if gq else 0}, "
                f"model gives {len(wq)} rows of {len(wq[0]) if wq else 0}")
    for s, (grow, wrow) in enumerate(zip(gq, wq)):
        for a, (g, w) in enumerate(zip(grow, wrow)):
            if g != w:
                return f"{what} entry (state {s}, action {a}) differs: backend gave {g}, model gives {w}"
    return None


def first_learn_difference(got, want):
    """A sentence naming the first difference of two :class:`sw.learn.LearnResult` objects, or None.

    Looks at the records first (the first differing one, then their number),
    then the Q-table (its shape, then the first differing entry (state, action)
    in state order), then, for double Q-learning (docs/spec.md 9.10), the tables ``q_a`` and ``q_b``,
    then the policy words, then the saturation flag.
    """
    for i, (g, w) in enumerate(zip(got.records, want.records)):
        if g != w:
            return f"record {i} differs: backend gave {g.as_dict()}, model gives {w.as_dict()}"
    if len(got.records) != len(want.records):
        return f"backend gave {len(got.records)} records, model gives {len(want.records)}"
    diff = _table_difference(got.q, want.q, "Q-table")
    if diff:
        return diff
    for name in ("q_a", "q_b"):    # double Q-learning (docs/spec.md 9.10): both tables, not only their mean
        if getattr(want, name, None) is not None:
            diff = _table_difference(getattr(got, name, None), getattr(want, name), f"table {name}")
            if diff:
                return diff
    for s, (g, w) in enumerate(zip(got.policy, want.policy)):
        if int(g) != int(w):
            return f"policy word of state {s} differs: backend gave {int(g):#x}, model gives {int(w):#x}"
    if len(got.policy) != len(want.policy):
        return f"backend gave {len(got.policy)} policy words, model gives {len(want.policy)}"
    if bool(got.saturated) != bool(want.saturated):
        return (f"saturated differs: backend gave {str(bool(got.saturated)).lower()}, "
                f"model gives {str(bool(want.saturated)).lower()}")
    return None


def first_agents_difference(got, want):
    """A sentence naming the first run whose result differs from the model's, and how; or None."""
    if len(got) != len(want):
        return f"backend gave {len(got)} runs, model gives {len(want)}"
    for k, (g, w) in enumerate(zip(got, want)):
        diff = first_learn_difference(g, w)
        if diff:
            return f"run {k}: {diff}"
    return None
