"""The on-chip learner's wall-bump hazard as a waveform, from a VCD of a short learning run.

A bump into a wall leaves the agent in the same state (s' = s), so the next
step reads the very row this step updates: a read-after-write hazard at
every bump. The learner resolves it without a stall (docs/spec.md section 9.6):
the *now lane* applies the bump's update in the step's own cycle, with m the
maximum of the row already in hand, and the next cycle's row read returns the
new value. :func:`learner_pictures` runs a few episodes on the learner in
``amaranth.sim`` (checked against the fixed-point model), finds such a bump in
the VCD and draws the cycles around it: the row read, both lanes' writes, the
chosen and executed actions. It prefers a bump whose update changes the
entry and whose next step chooses the same action again, so the forwarded
value is what that choice reads.
"""

from dataclasses import dataclass, replace
from pathlib import Path

from sw.learn import learn as model_learn

from ..actions import action_set
from qaccel.backends.amaranth.learner import learn_amaranth
from qaccel.runs.learning import first_learn_difference
from ..memmap import MemMap
from ..tiles import Tile
from .vcd import read_vcd
from .waveform import Mark, Row, draw_waveform

#: Short names of the action codes.
ACTION_NAMES = {4: ("L", "R", "U", "D"), 8: ("L", "UL", "U", "UR", "R", "DR", "D", "DL")}


@dataclass
class HazardPicture:
    """What :func:`learner_pictures` found and drew: the bump in ``cycle`` (step ``step`` of
    ``episode``) at ``position``, whose now-lane update took entry ``entry`` from ``old`` to
    ``new`` (W-bit integers at ``frac_bits``), read back in the next cycle, where the step chose
    ``next_chosen``. ``equal_to_model`` compares the run with the fixed-point model."""

    episodes: int
    equal_to_model: bool
    difference: str | None
    vcd: str
    wave: object = None           # waveform.Waveform, None if the run had no such bump
    cycle: int | None = None
    episode: int | None = None
    step: int | None = None
    position: tuple | None = None
    entry: int | None = None
    old: int | None = None
    new: int | None = None
    next_chosen: int | None = None
    frac_bits: int = 0


def learner_signals(n_actions):
    """The learner's signals the hazard waveform reads from the VCD."""
    return (("trace__valid", "trace__episode", "trace__step", "top.a", "top.b", "trace__chosen", "trace__executed",
             "coord_unit.bump", "trace__tile", "step_counter.count", "trace__a_valid", "trace__a_addr",
             "trace__a_entry", "trace__a_value", "trace__b_valid", "trace__b_addr", "trace__b_entry",
             "trace__b_value") + tuple(f"top.row[{k}]" for k in range(n_actions)))


def find_bump(samples, memmap, n_actions, q_bits):
    """The cycle of a bump whose now-lane update the next cycle, in the same state, reads back
    changed (preferring one whose next step chooses the same entry), or None."""
    sg = _signed(q_bits)
    found = []
    for k in range(len(samples["trace__valid"]) - 1):
        if not (samples["trace__valid"][k] and samples["coord_unit.bump"][k] and samples["trace__b_valid"][k]):
            continue
        a, b = samples["top.a"][k], samples["top.b"][k]
        c, new = samples["trace__b_entry"][k], sg(samples["trace__b_value"][k])
        row = [sg(samples[f"top.row[{i}]"][k]) for i in range(n_actions)]
        after = [sg(samples[f"top.row[{i}]"][k + 1]) for i in range(n_actions)]
        same_state = (samples["top.a"][k + 1], samples["top.b"][k + 1]) == (a, b)
        if (samples["trace__b_addr"][k] == memmap.address(a, b) and samples["trace__valid"][k + 1] and same_state
                and after[c] == new != row[c]):
            found.append((samples["trace__chosen"][k + 1] != c, k))
    return min(found)[1] if found else None


def _signed(bits):
    return lambda v: v - (1 << bits) if v >> (bits - 1) else v


def learner_pictures(grid, cfg, q_init, outdir, prefix="learner", episodes=3, before=2, after=6):
    """A ``episodes``-episode run of ``cfg`` (a LearnConfig) from ``q_init`` (W-bit integers, or None)
    on the learner with a VCD, into ``outdir`` (``prefix.vcd``, ``prefix.wave_bump.png``); returns
    the :class:`HazardPicture`."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    run = replace(cfg, episodes=episodes)
    vcd = outdir / f"{prefix}.vcd"
    got, _ = learn_amaranth(grid, run, q_init, trace=[], vcd=vcd)   # trace: the design with its trace port
    diff = first_learn_difference(got, model_learn(grid, run, q_init))
    out = HazardPicture(episodes=episodes, equal_to_model=diff is None, difference=diff, vcd=str(vcd),
                        frac_bits=run.q_frac)
    n, w, mm = run.n_actions, run.q_bits, MemMap(grid.rows, grid.cols)
    samples = read_vcd(vcd).cycles(learner_signals(n))
    k = find_bump(samples, mm, n, w)
    if k is None:
        return out
    sg = _signed(w)
    c = samples["trace__b_entry"][k]
    out.cycle, out.episode, out.step = k, samples["trace__episode"][k], samples["trace__step"][k]
    out.position = (samples["top.a"][k], samples["top.b"][k])
    out.entry, out.new = c, sg(samples["trace__b_value"][k])
    out.old = sg(samples[f"top.row[{c}]"][k])
    out.next_chosen = samples["trace__chosen"][k + 1]
    first, last = max(0, k - before), min(len(samples["trace__valid"]) - 1, k + after)
    names = ACTION_NAMES[n]
    scale = 2.0 ** run.q_frac
    text = f"{{:.{max(2, min(5, (run.q_frac * 3 + 9) // 10))}f}}"

    def value(v):
        return text.format(v / scale)

    cut = {name: v[first:last + 1] for name, v in samples.items()}
    taken = cut["trace__valid"]

    def when(flags, values):
        return [v if f else None for v, f in zip(values, flags)]

    def lane(prefix_):
        return when(cut[f"trace__{prefix_}_valid"],
                    [(mm.cell(addr), e, sg(v)) for addr, e, v in
                     zip(cut[f"trace__{prefix_}_addr"], cut[f"trace__{prefix_}_entry"], cut[f"trace__{prefix_}_value"])])

    def write_text(x):
        (a, b), e, v = x
        return f"Q[{a},{b}][{names[e]}] ← {value(v)}"

    rows = [Row("clk", [1] * len(taken), "clock"), Row("step taken", taken, "bit"),
            Row("position (a, b)", list(zip(cut["top.a"], cut["top.b"])), "bus", lambda p: f"{p[0]},{p[1]}"),
            Row("chosen action c", when(taken, cut["trace__chosen"]), "bus", lambda x: names[x]),
            Row("executed action", when(taken, cut["trace__executed"]), "bus", lambda x: names[x]),
            Row("bump (stays put)", when(taken, cut["coord_unit.bump"]), "bit"),
            Row("tile there", when(taken, cut["trace__tile"]), "bus", lambda t: Tile(t).name)]
    rows += [Row(f"row read: Q[s][{names[i]}]", [sg(v) for v in cut[f"top.row[{i}]"]], "bus", value)
             for i in range(n)]
    rows += [Row("now lane writes", lane("b"), "bus", write_text),
             Row("late lane writes", lane("a"), "bus", write_text),
             Row("step counter", cut["step_counter.count"], "bus")]
    a, b = out.position
    marks = [Mark(k, f"bump: now lane writes Q[{a},{b}][{names[c]}]"),
             Mark(k + 1, "same row read: new value, no stall", "#a6d96a")]
    out.wave = draw_waveform(
        rows, first, outdir / f"{prefix}.wave_bump.png",
        f"on-chip learner, {grid.name}: a wall bump at ({a},{b}) in cycle {k}: the now lane writes "
        f"Q[{a},{b}][{names[c]}] {value(out.old)} -> {value(out.new)},\nand cycle {k + 1}, in the same state, "
        "reads the new value (the hazard forwarded, no stall)", marks,
        note=f"Q values are q / 2^{run.q_frac}; "
             + ", ".join(f"{x} = {y}" for x, y in zip(names, action_set(n).names))
             + "; late lane: an update applied with the next cycle's row read", cycle_inches=1.15)
    return out

