"""Per-run settings of the eight-learner top (docs/spec.md section 9.7, "Per-run settings").

With the elaboration option ``run_settings`` the top holds a run-settings memory of one word per run
(:func:`settings_layout`): the run's alpha_q, gamma_q, e0, e_min, decay_q, PRNG seed, episodes and
start rule. A learner reads run j's word (an asynchronous read at the queue's ``next_run``) in the
cycle it starts run j and carries what later passes need in its context (:data:`CARRIED`, as
``s_<name>`` fields); :class:`RunSettings` is the mixin of
:class:`gateware.learn.eight.EightLearners` that picks, for every use, the run's value or the
job's configuration register.
"""

from amaranth.lib import data, memory
from amaranth.lib.wiring import Out

from qaccel.learnconfig import FRACTION_BITS, RUN_BITS

#: The ring's learners: a job with per-run settings has at least this many runs.
AGENTS = 8

#: The settings a learner carries around the ring (the others, seed and e0, are used once, at the
#: start of the run); ``last`` is episodes - 1.
CARRIED = ("alpha", "gamma", "eps_min", "decay", "last", "start_a", "start_b")


def settings_layout(row_bits, col_bits, episode_bits, random_starts=False):
    """The word of one run: the fractions (16 bits each), ``seed`` (32), ``episodes``
    (``episode_bits``), the start cell and, with ``random_starts``, whether its episodes start at a
    drawn cell (1) or at the start cell (0)."""
    fb = FRACTION_BITS
    fields = {"alpha": fb, "gamma": fb, "eps0": fb, "eps_min": fb, "decay": fb, "seed": 32,
              "episodes": episode_bits, "start_a": row_bits, "start_b": col_bits}
    if random_starts:
        fields["random_starts"] = 1
    return data.StructLayout(fields)


def settings_words(settings, layout):
    """The memory's initial contents: ``settings`` (dicts of :func:`settings_layout`'s fields), checked
    and as dicts of ints. ValueError naming the run and field of a value that does not fit, a seed or
    episodes of 0, or a word with a field missing or unknown."""
    words = []
    for j, s in enumerate(settings):
        if set(s) != set(layout.members):
            raise ValueError(f"run settings {j}: expected the fields {sorted(layout.members)}, got {sorted(s)}")
        word = {name: int(s[name]) for name in layout.members}
        for name, field in layout:
            if not 0 <= word[name] < 1 << field.width:
                raise ValueError(f"run settings {j}: {name} {word[name]} does not fit {field.width} bits")
        if word["seed"] == 0 or word["episodes"] == 0:
            raise ValueError(f"run settings {j}: seed and episodes must not be 0")
        words.append(word)
    return words


class RunSettings:
    """The settings part of :class:`~gateware.learn.eight.EightLearners` (a mixin; ``e`` is the
    elaboration's namespace, ``c`` a stage's context registers).

    Member ``settings_wr`` (only with ``run_settings``): ``Out(memory.WritePort.Signature(RUN_BITS,
    shape=settings_layout(...)))``, the host's write of run ``addr``'s word, dropped while busy.
    """

    def _settings_port(self, run_settings):
        """Called by ``__init__`` (the memmap and options set): ``self.run_settings`` (the checked
        initial words, or None) and the member it adds to the signature (none without)."""
        self.run_settings = None
        if run_settings is None:
            return {}
        mm = self.memmap
        self.settings_layout = settings_layout(mm.row_bits, mm.col_bits, self.episode_bits, self.with_random_starts)
        if not AGENTS <= len(run_settings) <= 1 << RUN_BITS:
            raise ValueError(f"EightLearners: run_settings must have {AGENTS}..{1 << RUN_BITS} words")
        self.run_settings = settings_words(run_settings, self.settings_layout)
        return {"settings_wr": Out(memory.WritePort.Signature(addr_width=RUN_BITS, shape=self.settings_layout))}

    def _settings_memory(self, m, e):
        """The run-settings memory (with ``run_settings``): the host's write port ``settings_wr``
        (dropped while busy), ``e.word`` the word of the run ``e.next_run`` starts."""
        e.word = None
        if self.run_settings is None:
            return
        m.submodules.settings = mem = memory.Memory(shape=self.settings_layout, depth=len(self.run_settings),
                                                    init=self.run_settings)
        wr, rd = mem.write_port(), mem.read_port(domain="comb")
        m.d.comb += [wr.addr.eq(self.settings_wr.addr), wr.data.eq(self.settings_wr.data),
                     wr.en.eq(self.settings_wr.en & ~e.busy), rd.addr.eq(e.next_run)]
        with m.If(e.busy & self.settings_wr.en):
            m.d.sync += e.wr_ignored.eq(1)
        e.word = rd.data

    def _settings_context(self, e):
        """The context fields of the carried settings (none without ``run_settings``)."""
        if self.run_settings is None:
            return {}
        fb, mm = FRACTION_BITS, e.mm
        shapes = dict(alpha=fb, gamma=fb, eps_min=fb, decay=fb, last=self.episode_bits, start_a=mm.row_bits,
                      start_b=mm.col_bits)
        if self.with_random_starts:
            shapes["random_starts"] = 1
        return {f"s_{k}": v for k, v in shapes.items()}

    def _setting(self, e, c, name):
        """The value of setting ``name`` for the learner whose context is ``c``: its run's (carried), or
        the job's configuration register (``last``: the latched episodes - 1)."""
        if self.run_settings is not None:
            return c[f"s_{name}"]
        return e.last_episode if name == "last" else e.cfg[name]

    def _settings_begin(self, e):
        """The statements that start run ``e.next_run`` from its word (with ``run_settings``): P0's
        position, PRNG state, threshold and carried settings."""
        c_in, w = e.p[0], e.word
        out = [c_in["a"].eq(w["start_a"]), c_in["b"].eq(w["start_b"]), c_in["x"].eq(w["seed"]),
               c_in["e"].eq(w["eps0"])]
        out += [c_in[f"s_{k}"].eq(w[k]) for k in CARRIED if k != "last"]
        out.append(c_in["s_last"].eq(w["episodes"] - 1))
        if self.with_random_starts:
            out.append(c_in["s_random_starts"].eq(w["random_starts"]))
        return out
