"""A fault-injection campaign on the accelerator's memories (docs/spec.md section 10.4).

:func:`plan` draws the upsets (which run gets one, which stored bit(s) of which word, at which
cycle), a backend that serves the kind ``faults`` runs them (:mod:`qaccel.backends.amaranth.faults`,
:mod:`qaccel.backends.verilator.faults`), :func:`outcome` counts each run against the model's
records of the fault-free run, and :func:`campaign` does all three and returns a
:class:`Campaign`. Every outcome is also checked against what the software codec
(:mod:`qaccel.ecc`) says of the flipped word (:func:`allowed`): an outcome the code cannot
produce is counted in ``unexpected``.
"""

import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from sw.model import run as model_run

from qaccel import ecc as code
from qaccel.ecc import OUTCOMES
from qaccel.errors import UserError
from qaccel.backends.base import MEMORIES, Upset
from qaccel.backends.registry import backend as get_backend
from qaccel.backends.registry import names
from qaccel.runconfig import RUN_LATENCY

#: ``--backend`` of ``qaccel faults``: the backends that serve the kind ``faults``.
FAULT_BACKENDS = names("faults")
#: The inference tops' memories, and the memory names ``--memory`` knows of (the learner's ``qtable``).
KNOWN_MEMORIES = (*MEMORIES, "qtable")


def memory_words(image, ecc):
    """``{name: (k, stored words)}`` of the inference memories of ``image`` under code ``ecc``."""
    return {"env": (2, [code.encode(ecc, 2, w) for w in image.env]),
            "policy": (image.word_bits, [code.encode(ecc, image.word_bits, w) for w in image.policy])}


def choose_memories(memory):
    """The memories ``--memory`` names (``all``: every one of the inference tops)."""
    if memory == "all":
        return tuple(MEMORIES)
    if memory not in MEMORIES:
        have = "the inference accelerator's memories are env and policy; no qtable (the learner's)" \
            if memory == "qtable" else f"expected one of {', '.join(MEMORIES)} or all"
        raise UserError(f"--memory {memory}: the design has no such memory ({have})")
    return (memory,)


def reference(grid, q, run, runs):
    """The model's records of the fault-free run ``i`` (seed ``i + 1``) for ``i`` in ``range(runs)``."""
    return [model_run(grid, q, run.episodes, run.max_steps, run.epsilon, i + 1, run.slippery) for i in range(runs)]


def plan(image, run, wants, upsets, bits=1, rate=1.0, memory="all", at=None, seed=1):
    """The :class:`Upset` of each of the ``upsets`` runs (run i: seed i + 1, fault-free records ``wants[i]``).

    A run gets an upset with probability ``rate``; its first bit is uniform over every stored bit of
    the chosen memories, its second (``bits`` 2) uniform over the other bits of the same word; its
    cycle uniform over the fault-free run's cycles (or ``at``). Bad values raise
    :class:`~qaccel.errors.UserError` naming the flag."""
    if not isinstance(upsets, int) or upsets < 1:
        raise UserError(f"--upsets {upsets}: expected at least 1")
    if bits not in (1, 2):
        raise UserError(f"--bits {bits}: expected 1 or 2 (flipped bits of one word)")
    if not 0.0 <= rate <= 1.0:
        raise UserError(f"--rate {rate}: expected a probability in [0, 1] (the share of runs with an upset)")
    names = choose_memories(memory)
    words = memory_words(image, run.ecc)
    widths = {m: code.stored_bits(run.ecc, words[m][0]) for m in names}
    if bits > min(widths.values()):
        raise UserError(f"--bits {bits}: a word of {min(widths.values())} stored bits cannot take {bits} flips")
    cycles = [sum(r.steps for r in w) + RUN_LATENCY[run.arch] for w in wants]
    if at is not None and not 0 <= at < min(cycles):
        raise UserError(f"--at {at}: expected a cycle 0..{min(cycles) - 1} (the shortest fault-free run "
                        f"takes {min(cycles)} cycles)")
    rng = np.random.default_rng(seed)
    sizes = [len(words[m][1]) * widths[m] for m in names]
    out = []
    for i in range(upsets):
        if rng.random() >= rate:
            out.append(Upset(seed=i + 1))
            continue
        bit = int(rng.integers(sum(sizes)))
        k = next(j for j in range(len(names)) if bit < sum(sizes[:j + 1]))
        bit -= sum(sizes[:k])
        name = names[k]
        address, first = divmod(bit, widths[name])
        flips = 1 << first
        if bits == 2:
            other = int(rng.integers(widths[name] - 1))
            flips |= 1 << (other + (other >= first))
        cycle = at if at is not None else int(rng.integers(cycles[i]))
        out.append(Upset(seed=i + 1, cycle=cycle, memory=name, address=address, flips=flips))
    return out


def allowed(ecc, k, word, flips):
    """The outcomes the code allows for ``word`` (stored) with ``flips``: what :func:`qaccel.ecc.decode`
    says of the flipped word, or ``masked`` (the word is not read again, or the bits do not matter)."""
    _, verdict = code.decode(ecc, k, word ^ flips)
    return {code.OK: {"masked", "silent"}, code.CORRECTED: {"masked", "corrected"},
            code.UNCORRECTABLE: {"masked", "detected"}}[verdict]


def outcome(records, status, want):
    """The outcome of a run (docs/spec.md section 10.4) from its records, its ECC ``status`` and the
    model's fault-free records ``want``; and whether the status agrees with itself (the sticky flag
    set exactly when an uncorrectable use was counted, which is exactly when a record is marked).

    ``silent``: a record differs from the model's (the mark aside) with no mark on it or on an earlier
    record. A record that differs after a marked one is the error's consequence, announced: the marked
    episode went elsewhere, took another number of steps, and so left the PRNG at another draw for
    every episode after it."""
    marks = [r.ecc_error for r in records]
    consistent = bool(status["error"]) == (status["detected"] > 0) == any(marks)
    if len(records) != len(want) or any(replace(r, ecc_error=0) != w and not any(marks[:i + 1])
                                        for i, (r, w) in enumerate(zip(records, want))):
        return "silent", consistent
    if status["detected"]:
        return "detected", consistent
    if status["corrected"]:
        return "corrected", consistent
    return "masked", consistent and records == want


@dataclass
class Campaign:
    """The counts of a campaign (the ``qaccel faults --json`` object, docs/spec.md section 10.4)."""

    map: str
    arch: str
    ecc: str
    bits: int
    backend: str
    seed: int
    runs: int
    injected: int = 0
    controls: int = 0
    masked: int = 0
    corrected: int = 0
    detected: int = 0
    silent: int = 0
    unexpected: int = 0
    rates: dict = field(default_factory=dict)
    by_memory: dict = field(default_factory=dict)
    verdicts: dict = field(default_factory=dict)   # what the code makes of each flipped word (qaccel.ecc)
    seconds: float = 0.0
    problems: list = field(default_factory=list)

    def as_json(self):
        d = asdict(self)
        d["problems"] = d["problems"][:10]
        return d

    def summary(self):
        """One paragraph: the counts and rates, as ``qaccel faults`` prints them."""
        n = max(1, self.injected)
        parts = ", ".join(f"{k} {getattr(self, k)} ({100 * getattr(self, k) / n:.2f} %)" for k in OUTCOMES)
        text = (f"faults: {self.map}, {self.arch} top, ecc {self.ecc}, {self.bits}-bit upsets on {self.backend}: "
                f"{self.injected} injected ({self.controls} control runs): {parts}; unexpected {self.unexpected}; "
                f"{self.seconds:.1f} s")
        return text + "".join(f"\n  unexpected: {p}" for p in self.problems[:5])


def count(result, upsets, outputs, wants, words, ecc):
    """Add the outcomes of ``outputs`` (``(records, status)`` per upset) to ``result``."""
    for u, (records, status), want in zip(upsets, outputs, wants):
        got, consistent = outcome(records, status, want)
        if u.memory is None:
            result.controls += 1
            if got != "masked" or not consistent:
                result.unexpected += 1
                result.problems.append(f"control run (seed {u.seed}) came out {got}")
            continue
        result.injected += 1
        setattr(result, got, getattr(result, got) + 1)
        mem = result.by_memory.setdefault(u.memory, {"injected": 0, **{k: 0 for k in OUTCOMES}})
        mem["injected"] += 1
        mem[got] += 1
        k, stored = words[u.memory]
        verdict = code.decode(ecc, k, stored[u.address] ^ u.flips)[1]
        result.verdicts[verdict] = result.verdicts.get(verdict, 0) + 1
        ok = allowed(ecc, k, stored[u.address], u.flips)
        if got not in ok or not consistent:
            result.unexpected += 1
            result.problems.append(f"{u}: {got}{'' if consistent else ' (inconsistent status)'}, "
                                   f"the code allows {sorted(ok)}")
    n = max(1, result.injected)
    result.rates = {k: getattr(result, k) / n for k in OUTCOMES}
    return result


def campaign(grid, q, image, run, upsets, bits=1, rate=1.0, memory="all", at=None, seed=1, backend="verilator",
             wants=None, workdir=None, cache=None):
    """Plan, run and count a campaign of ``upsets`` runs of ``run`` (a RunConfig: episodes, steps,
    epsilon, slip, arch, ecc; its seed is replaced by each run's) on ``image`` (``pack(grid, q)``).
    ``wants`` (the :func:`reference` records) may be given to reuse them across campaigns."""
    runner = get_backend(backend, "faults")
    runner.check("faults", grid, starts=run.starts)
    wants = wants if wants is not None else reference(grid, q, run, upsets)
    ups = plan(image, run, wants[:upsets], upsets, bits, rate, memory, at, seed)
    t0 = time.perf_counter()
    outputs = runner.faults(image, grid.start, run, ups, workdir=workdir, cache=cache)
    result = Campaign(map=grid.name, arch=run.arch, ecc=run.ecc, bits=bits, backend=backend, seed=seed, runs=upsets)
    count(result, ups, outputs, wants, memory_words(image, run.ecc), run.ecc)
    result.seconds = time.perf_counter() - t0
    return result
