"""On-chip learning runs on a backend, and checking a hardware backend against the model (docs/spec.md section 9).

Every backend of :data:`qaccel.backends.registry.BACKENDS` that serves the kind ``learn``:
``model`` (the fixed-point software model, :func:`sw.learn.learn`), ``amaranth`` (the learner
gateware in ``amaranth.sim``), ``iverilog`` (its Verilog under Icarus), ``gate`` (the synthesised
netlist under Icarus) and ``verilator``. Each backend's ``learn`` has the signature
``learn(grid, cfg, q_init=None, **options) -> (LearnResult, cycles)`` with ``cfg`` a
:class:`qaccel.learnconfig.LearnConfig`, ``q_init`` the starting table of
integers (or None), and ``cycles`` the clock cycles from start to done, the
read-back excluded (None for the model).
"""

from qaccel.backends.registry import backend as get_backend
from qaccel.record import as_dicts


def learn_on(backend, grid, cfg, q_init=None, **options):
    """Run a learning run on ``backend``: ``(LearnResult, cycles)``. The ``gate`` backend takes the
    learner's flat netlist as ``netlist=``; without one the learner is synthesised first (minutes)."""
    return get_backend(backend, "learn").learn(grid, cfg, q_init=q_init, **options)


def as_json(result, cycles, backend):
    """The ``qaccel learn --json`` object (docs/spec.md section 9.4; ``ecc`` with a memory code, 10.3)."""
    ecc = getattr(result, "ecc", None)
    out = {"episodes": as_dicts(result.records, ecc=ecc is not None), "q": [[int(v) for v in row] for row in result.q],
           "policy": [int(w) for w in result.policy], "saturated": bool(result.saturated),
           "cycles": cycles, "backend": backend}
    if ecc is not None:
        out["ecc"] = {**ecc, "marked_episodes": [r.episode for r in result.records if r.ecc_error]}
    return out


def first_learn_difference(got, want):
    """A sentence naming the first difference of two :class:`sw.learn.LearnResult` objects, or None.

    Looks at the records first (the first differing one, then their number),
    then the Q-table (its shape, then the first differing entry (state, action)
    in state order), then the policy words, then the saturation flag.
    """
    for i, (g, w) in enumerate(zip(got.records, want.records)):
        if g != w:
            return f"record {i} differs: backend gave {g.as_dict()}, model gives {w.as_dict()}"
    if len(got.records) != len(want.records):
        return f"backend gave {len(got.records)} records, model gives {len(want.records)}"
    gq, wq = [[int(v) for v in row] for row in got.q], [[int(v) for v in row] for row in want.q]
    if [len(r) for r in gq] != [len(r) for r in wq]:
        return (f"Q-table shape differs: backend gave {len(gq)} rows of {len(gq[0]) if gq else 0}, "
                f"model gives {len(wq)} rows of {len(wq[0]) if wq else 0}")
    for s, (grow, wrow) in enumerate(zip(gq, wq)):
        for a, (g, w) in enumerate(zip(grow, wrow)):
            if g != w:
                return f"Q-table entry (state {s}, action {a}) differs: backend gave {g}, model gives {w}"
    for s, (g, w) in enumerate(zip(got.policy, want.policy)):
        if int(g) != int(w):
            return f"policy word of state {s} differs: backend gave {int(g):#x}, model gives {int(w):#x}"
    if len(got.policy) != len(want.policy):
        return f"backend gave {len(got.policy)} policy words, model gives {len(want.policy)}"
    if bool(got.saturated) != bool(want.saturated):
        return (f"saturated differs: backend gave {str(bool(got.saturated)).lower()}, "
                f"model gives {str(bool(want.saturated)).lower()}")
    return None
