"""The hardware runs behind the pictures, in ``amaranth.sim``: episode paths, visits and waveforms.

:func:`inference_pictures` runs a packed table on the accelerator
(:class:`gateware.QAccelerator`) with its per-step trace, checks records and
trace against the reference model, and draws from the hardware's trace: the
visitation heat map of the whole run, one episode ending on an obstacle and
one reaching the goal (thesis Figs 3.11 and 3.12), and, from a VCD of the
same run up to those episodes, the accelerator's signals over the last
cycles of each (thesis Figs 3.15-3.17). The VCD is kept for GTKWave. The on-chip learner's
counterpart is :mod:`qaccel.pictures.hazard`.
"""

from dataclasses import asdict, dataclass
from pathlib import Path

from sw.model import run as model_run

from ..actions import action_set
from ..pack import pack
from ..runconfig import RunConfig
from qaccel.backends.amaranth.inference import simulate_amaranth
from qaccel.runs.inference import first_difference
from ..tiles import Tile
from .episodes import episode_path, episode_steps, pick_episodes, visitation
from .report_md import ENDS
from .vcd import read_vcd
from .waveform import Mark, Row, draw_waveform

#: Short names of the action codes, as the waveforms write them.
ACTION_NAMES = {4: ("L", "R", "U", "D"), 8: ("L", "UL", "U", "UR", "R", "DR", "D", "DL")}


@dataclass
class InferencePictures:
    """The pictures of one table on the accelerator: ``paths`` and ``waves`` keyed ``"O"`` (an
    episode ending on an obstacle) and ``"E"`` (one reaching the goal), each present if the
    run had such an episode among its first ``pick_within``; ``equal_to_model`` compares the
    run's records and per-step trace with the model's (``difference`` names the first)."""

    table: str
    run: dict
    equal_to_model: bool
    difference: str | None
    visits: object                 # episodes.Visits, or None
    paths: dict
    waves: dict
    vcd: str | None
    pick_within: int


def _first_trace_difference(got, want):
    for i, (g, w) in enumerate(zip(got, want)):
        if tuple(g) != (w.episode, w.step, w.a, w.b, w.action, w.tile, w.chosen):
            return f"trace step {i} differs: hardware {tuple(g)}, model {w}"
    return None if len(got) == len(want) else f"hardware traced {len(got)} steps, model {len(want)}"


def _tile(v):
    return Tile(v).name


def inference_rows(samples, first, last, n_actions):
    """The :class:`Row` list of the inference waveform for cycles ``first`` .. ``last`` of ``samples``
    (:meth:`~qaccel.pictures.vcd.Waves.cycles` of :data:`INFERENCE_SIGNALS`)."""
    cut = {name: v[first:last + 1] for name, v in samples.items()}
    taken = cut["trace__valid"]
    names = ACTION_NAMES[n_actions]

    def when_step(values):
        return [v if t else None for v, t in zip(values, taken)]

    valid = cut["results__valid"]
    record = [f"{_tile(t)}, {s} steps" if v else None
              for v, t, s in zip(valid, cut["results__payload.last_tile"], cut["results__payload.steps"])]
    return [
        Row("clk", [1] * len(taken), "clock"),
        Row("step taken", taken, "bit"),
        Row("position (a, b)", list(zip(cut["top.a"], cut["top.b"])), "bus", lambda p: f"{p[0]},{p[1]}"),
        Row("chosen action", when_step(cut["trace__chosen"]), "bus", lambda c: names[c]),
        Row("executed action", when_step(cut["trace__action"]), "bus", lambda c: names[c]),
        Row("moved to (a, b)", when_step(list(zip(cut["trace__a"], cut["trace__b"]))), "bus",
            lambda p: f"{p[0]},{p[1]}"),
        Row("tile there", when_step(cut["trace__tile"]), "bus", _tile),
        Row("step counter", cut["step_counter.count"], "bus"),
        Row("episode counter", cut["episode_counter.count"], "bus"),
        Row("ends (O, E or limit)", when_step(cut["ends"]), "bit"),
        Row("results.valid", valid, "bit"),
        Row("results.ready", cut["results__ready"], "bit"),
        Row("record (tile, steps)", record, "bus"),
    ]


#: The accelerator's signals the inference waveform reads from the VCD.
INFERENCE_SIGNALS = ("trace__valid", "trace__episode", "top.a", "top.b", "trace__chosen", "trace__action",
                     "trace__a", "trace__b", "trace__tile", "step_counter.count", "episode_counter.count",
                     "ends", "results__valid", "results__ready", "results__payload.last_tile",
                     "results__payload.steps")


def episode_window(samples, episode, window):
    """``(first, last, last step)`` cycles: the last ``window`` steps of ``episode`` and the two
    cycles after its last step (the record is valid in the first of them)."""
    cycles = [k for k, (v, e) in enumerate(zip(samples["trace__valid"], samples["trace__episode"]))
              if v and e == episode]
    end = cycles[-1]
    first = max(cycles[0] - 1, cycles[-min(window, len(cycles))])
    return first, min(end + 2, len(samples["trace__valid"]) - 1), end


def inference_pictures(grid, q, run, outdir, prefix, table, image=None, pick_within=40, window=10,
                       visits=True, waves=True):
    """The pictures of ``q`` on ``grid`` for ``run`` (a RunConfig) into ``outdir`` (files
    ``prefix.*``); returns :class:`InferencePictures`. ``visits`` False: no heat map, and only the
    first ``pick_within`` episodes of ``run`` are run; ``waves`` False: no VCD and no waveforms."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    image = image or pack(grid, q)
    n = len(q[0])
    if not visits:
        run = RunConfig.make(min(run.episodes, pick_within), run.max_steps, run.epsilon, run.seed, run.slippery,
                             episode_bits=run.episode_bits, step_bits=run.step_bits)
    trace, want_trace = [], []
    records, _ = simulate_amaranth(image, grid.start, run, trace=trace)
    want = model_run(grid, q, run.episodes, run.max_steps, run.epsilon, run.seed, run.slippery, trace=want_trace)
    diff = first_difference(records, want) or _first_trace_difference(trace, want_trace)
    mode = "slippery" if run.slippery else "deterministic"
    heat = None
    if visits:
        heat = visitation(grid, trace, run.episodes, outdir / f"{prefix}.visits.png",
                          f"visits: {run.episodes:,} {mode} episodes, {len(trace):,} steps (hardware trace)")
    early = [t for t in trace if t.episode < pick_within]
    picks = pick_episodes(records[:pick_within], early)
    paths, drawn, vcd = {}, {}, None
    for kind, e in picks.items():
        paths[kind] = episode_path(grid, episode_steps(trace, e), outdir / f"{prefix}.path_{ENDS[kind]}.png",
                                   n_actions=n)
    if picks and waves:
        upto = max(picks.values()) + 1              # the same run, up to the later of the two episodes
        vrun = RunConfig.make(upto, run.max_steps, run.epsilon, run.seed, run.slippery,
                              episode_bits=run.episode_bits, step_bits=run.step_bits)
        vcd = outdir / f"{prefix}.vcd"
        vrecords, _ = simulate_amaranth(image, grid.start, vrun, vcd=vcd)
        diff = diff or first_difference(vrecords, want[:upto])
        samples = read_vcd(vcd).cycles(INFERENCE_SIGNALS)
        for kind, e in picks.items():
            first, last, end = episode_window(samples, e, window)
            marks = [Mark(end, f"last step: {ENDS[kind]}"), Mark(end + 1, "record taken", "#a6d96a")]
            rec = records[e]
            drawn[kind] = draw_waveform(
                inference_rows(samples, first, last, n), first, outdir / f"{prefix}.wave_{ENDS[kind]}.png",
                f"accelerator signals: the last cycles of episode {e} ({rec.steps} steps, ends on "
                f"{_tile(rec.last_tile)}), {table}", marks,
                note="amaranth.sim VCD, sampled at each cycle's end; actions: "
                     + ", ".join(f"{k} {a}" for k, a in zip(ACTION_NAMES[n], action_set(n).names)))
    return InferencePictures(table=table, run=asdict(run), equal_to_model=diff is None, difference=diff,
                             visits=heat, paths=paths, waves=drawn, vcd=None if vcd is None else str(vcd),
                             pick_within=pick_within)
