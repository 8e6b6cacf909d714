"""The pipelined learner from 16 to 65,536 states: ``qaccel flow --sweep``'s learner rows.

:func:`learner_point` synthesises :class:`gateware.learn.pipelined.PipelinedLearner` for a side x
side map (OSU018 cells, OpenSTA) with each memory the SRAM macro model makes a macro
(:func:`qaccel.synth.sram_macro.is_macro`) replaced by a stand-in (:mod:`gateware.learn.stand_ins`:
one row of storage that keeps every address, data and enable bit the learner drives), the others
as flip-flops. The macros' area and clock are the model's (docs/sram.md), reported apart and never
added to the cell area. :func:`learner_sweep` runs the points as tasks
(:func:`~qaccel.runs.executor.run_here` / :func:`~qaccel.runs.executor.run_tasks`) and writes
``learner_sweep.json``, ``learner_sweep.md`` and ``metrics.json``, with the published
accelerators' own figures (:data:`qaccel.report.learn.PUBLISHED`) beside the table.
"""

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gateware.learn.pipelined import PipelinedLearner, check_lag, stages_for
from gateware.learn.stand_ins import stand_in_block

from qaccel.errors import UserError
from qaccel.flow.learn import PIPELINED_TOP
from qaccel.maps import random_map
from qaccel.pack import env_words
from qaccel.report.learn import PUBLISHED
from qaccel.report.metrics import LSWEEP_POINTS, write_metrics
from qaccel.runs.executor import run_here, run_tasks
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize
from qaccel.synth.sram_macro import CORNER, learner_memories, totals

#: The sides of the default sweep: 16 to 65,536 states.
SIDES = (4, 8, 16, 32, 64, 128, 256)
#: The learner of the sweep: W, and its episode and step counter widths.
Q_BITS, COUNTER_BITS = 16, 16
#: The seed of each point's random map (the netlist depends on the map's size only).
MAP_SEED = 1

#: FAQ through this project's OSU018 flow, as the issue gives it (not a run in this repository).
FAQ_OSU018 = ("FAQ at 16 states x 4 actions through this project's OSU018 flow: 209.5 MHz, 0.29 mm² "
              "(reported in the issue, not reproduced here)")


@dataclass
class LearnerPoint:
    """One point: the pipelined learner of a ``side`` x ``side`` map (``states`` = side²), ``actions``,
    ``stages`` update stages (``lag`` 0 or 3: 3; 5: 5), synthesised with ``stand_ins`` (the memory
    blocks that are macros, each a :class:`~gateware.learn.stand_ins.RowStandIn`).

    Areas in um² (OSU018 cells): ``cell_um2`` the whole netlist; ``stand_in_um2`` the stand-ins'
    storage blocks (``q_ram.stand_in``, ``env_sram.stand_in``: the one row, its parity XORs and the
    read register a macro holds), subtracted; ``logic_um2`` = ``cell_um2`` - ``stand_in_um2``, the
    learner in cells (the Q table's forward register, which a macro needs too, stays in it), of
    which ``ff_memory_um2`` are the memory blocks kept as flip-flops (``q_ram`` / ``env_sram`` with
    their submodules). ``cells`` and ``flip_flops`` are of ``logic_um2`` too.

    The macros (the model, at :data:`~qaccel.synth.sram_macro.CORNER`): ``macro_um2``,
    ``macro_count`` macros (``macros``: one line per memory), ``macro_clock_mhz`` the design clock
    they allow (None without a macro), ``read_fits`` whether their clock-to-Q plus the whole
    critical path fits in that cycle (as :func:`qaccel.report.sram.macro_section`).

    ``fmax_mhz``: OpenSTA Fmax of the logic (the stand-ins' paths included, the macros' timing
    not); ``clock_mhz`` = min(``fmax_mhz``, ``macro_clock_mhz``); ``updates_per_second`` at one
    update a cycle (lagged mode, docs/spec.md 9.8) at ``clock_mhz``; ``bram_updates_per_second`` the
    same at ``fmax_mhz``, i.e. with a memory that keeps up with the logic (FPGA block RAM, which the
    learner's tables map to: an assumption, not measured here). ``seconds``: the synthesis's wall time.
    """

    side: int
    states: int
    actions: int
    lag: int
    stages: int
    stand_ins: list
    cell_um2: float
    stand_in_um2: float
    logic_um2: float
    ff_memory_um2: float
    cells: int
    flip_flops: int
    macro_um2: float
    macro_count: int
    macros: list
    fmax_mhz: float | None
    macro_clock_mhz: float | None
    clock_mhz: float | None
    read_fits: bool | None
    updates_per_second: float | None
    bram_updates_per_second: float | None
    critical_path: str
    seconds: float


def check_sides(sides):
    """The sides as a tuple of ints; :class:`~qaccel.errors.UserError` unless each is 2..256 (a map holds
    a start and a goal) and there are 1 .. :data:`~qaccel.report.metrics.LSWEEP_POINTS` of them."""
    sides = tuple(sides)
    bad = [s for s in sides if isinstance(s, bool) or not isinstance(s, int) or not 2 <= s <= 256]
    if bad or not 1 <= len(sides) <= LSWEEP_POINTS:
        raise UserError(f"learner sweep sides {list(sides)}: expected 1 to {LSWEEP_POINTS} whole numbers "
                        "2..256 (the side of a square map)")
    return sides


def _check_lag(lag):
    try:
        check_lag(lag)
    except ValueError as err:
        raise UserError(f"learner sweep lag: {err}") from None


def learner_point(side, n_actions, outdir, liberty=None, lag=0):
    """Synthesise the pipelined learner of a seeded random ``side`` x ``side`` map with ``n_actions``
    actions (W = :data:`Q_BITS`, :data:`COUNTER_BITS`-bit counters, :func:`~gateware.learn.pipelined.stages_for`
    ``lag`` stages) into ``outdir``, each macro memory a stand-in; return its :class:`LearnerPoint`.
    ``liberty`` None is OSU018. Raises UserError for a bad side or lag."""
    check_sides((side,))
    _check_lag(lag)
    grid = random_map(side, side, np.random.default_rng(MAP_SEED))
    mems = learner_memories(side, side, n_actions, Q_BITS)
    stand_ins = [x.block for x in mems if x.macro]
    design = PipelinedLearner(side, side, n_actions, Q_BITS, episode_bits=COUNTER_BITS, step_bits=COUNTER_BITS,
                              env_init=env_words(grid), trace=False, stages=stages_for(lag),
                              stand_ins=frozenset(stand_ins))
    rep = synthesize(design, PIPELINED_TOP, outdir, liberty=liberty, generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
    asic, timing = rep.asic, rep.timing
    stand_in = [asic.blocks[stand_in_block(b)] for b in stand_ins]
    sub_um2 = sum(b.area_incl_submodules_um2 * b.instances for b in stand_in)
    ff_memory = sum(asic.blocks[x.block].area_incl_submodules_um2 * asic.blocks[x.block].instances
                    for x in mems if not x.macro) + 0.0
    tot = totals(mems)
    fmax = timing.fmax_mhz
    clock = min((f for f in (fmax, tot.fmax_mhz) if f is not None), default=None)
    fits = None
    if tot.count and fmax:
        fits = tot.read_ns + 1000.0 / fmax <= 1000.0 / tot.fmax_mhz
    return LearnerPoint(
        side=side, states=side * side, actions=n_actions, lag=lag, stages=stages_for(lag), stand_ins=stand_ins,
        cell_um2=asic.total_um2, stand_in_um2=sub_um2, logic_um2=asic.total_um2 - sub_um2, ff_memory_um2=ff_memory,
        cells=asic.total_cells - sum(b.cells * b.instances for b in stand_in),
        flip_flops=asic.total_flip_flops - sum(b.flip_flops * b.instances for b in stand_in),
        macro_um2=tot.area_um2, macro_count=tot.count,
        macros=[f"{x.name} {x.depth} x {x.width}: {x.model.count} x {x.model.macro}" for x in mems if x.macro],
        fmax_mhz=fmax, macro_clock_mhz=tot.fmax_mhz, clock_mhz=clock, read_fits=fits,
        updates_per_second=None if clock is None else clock * 1e6,
        bram_updates_per_second=None if fmax is None else fmax * 1e6,
        critical_path=timing.critical_path, seconds=rep.seconds.total)


def learner_task(task):
    """:func:`learner_point` of ``task`` = ``(args, kwargs)``: the module-level one-argument form
    :func:`~qaccel.runs.executor.run_tasks` calls."""
    args, kwargs = task
    return learner_point(*args, **kwargs)


def _num(x, fmt, scale=1.0):
    return "-" if x is None else format(x / scale, fmt)


def table_md(points):
    """The Markdown table of :class:`LearnerPoint` objects, one row per point."""
    lines = ["| states | grid | actions | logic cell area mm² | of which flip-flop memories mm² | cells | "
             "flip-flops | macros (model) | macro area mm² (model) | logic Fmax MHz | macro clock MHz (model) | "
             "learner clock MHz | M updates/s | M updates/s, block RAM at Fmax | synthesis s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in points:
        lines.append(f"| {p.states:,} | {p.side}x{p.side} | {p.actions} | {p.logic_um2 / 1e6:.4f} | "
                     f"{p.ff_memory_um2 / 1e6:.4f} | {p.cells:,} | {p.flip_flops:,} | {p.macro_count} | "
                     f"{p.macro_um2 / 1e6:.3f} | {_num(p.fmax_mhz, '.1f')} | {_num(p.macro_clock_mhz, '.1f')} | "
                     f"{_num(p.clock_mhz, '.1f')} | {_num(p.updates_per_second, '.1f', 1e6)} | "
                     f"{_num(p.bram_updates_per_second, '.1f', 1e6)} | {p.seconds:.0f} |")
    return "\n".join(lines)


def published_md():
    """The published accelerators' own figures (:data:`qaccel.report.learn.PUBLISHED`) and FAQ's OSU018
    figure from the issue, as Markdown lines."""
    lines = ["| design | technology | rate | algorithms | notes |", "|---|---|---|---|---|"]
    lines += [f"| {name} | {tech} | {rate} | {algos} | {notes} |" for name, tech, rate, algos, notes in PUBLISHED]
    return "\n".join(lines + ["", FAQ_OSU018 + "."])


def title(points):
    """The sweep's title, e.g. "The pipelined learner, 16 to 65,536 states"."""
    states = [p.states for p in points]
    return f"The pipelined learner, {min(states):,} to {max(states):,} states"


def learner_sweep_md(points):
    """The sweep's Markdown: the table, what its columns are, and the published figures beside it."""
    stages = sorted({p.stages for p in points})
    return "\n".join([
        table_md(points), "",
        f"The pipelined learner (`plearner_top`, {' and '.join(map(str, stages))} update stages), W = {Q_BITS}, "
        f"{COUNTER_BITS}-bit counters, a seeded random map of each size; OSU018 cells, OpenSTA at the typical "
        "corner (ideal clock, no wire load). A memory the GF180MCU SRAM macro model (docs/sram.md, corner "
        f"{CORNER}) makes a macro is synthesised as a stand-in of one row (gateware/learn/stand_ins.py) that "
        "keeps every address, data and enable bit the learner drives; the stand-ins' own cells (the row, its "
        "parity XORs and the read register a macro holds) are subtracted from the cell area, and the macros' "
        "area is the model's, apart, never added to it. The flip-flop memories column is the memory blocks "
        "kept as flip-flops, included in the cell area. The logic Fmax is the cells' (the stand-ins' parity "
        "XORs on the address and write-data paths included, the macros' timing not); the macro clock is the model's limit "
        "(the Q table's 1R1W access double pumped on 1RW macros); the learner clock is the lower of the two. "
        "Updates per second: one update a cycle (lagged mode, docs/spec.md 9.8) at the learner clock, and "
        "at the logic's Fmax with block RAM that keeps up (an FPGA-style memory; assumed, not measured).",
        "", "Beside it, the published accelerators' own figures (different technologies, each as its "
        "source reports it, so not a ranking):", "", published_md()])


def lsweep_metrics(points):
    """``metrics.json`` of the sweep: ``qaccel__lsweep__points`` and, for point ``i``, the names of
    docs/metrics.md ("The pipelined learner sweep")."""
    if len(points) > LSWEEP_POINTS:
        raise ValueError(f"{len(points)} learner sweep points: metrics.json names at most {LSWEEP_POINTS}")
    m = {"qaccel__lsweep__points": len(points)}
    for i, p in enumerate(points):
        k = f"qaccel__lsweep__point__{i}__"
        m.update({k + "states": p.states, k + "actions": p.actions, k + "logic__area": p.logic_um2,
                  k + "ff_memory__area": p.ff_memory_um2, k + "macro__area": p.macro_um2,
                  k + "macro__count": p.macro_count, k + "fmax__mhz": p.fmax_mhz, k + "clock__mhz": p.clock_mhz,
                  k + "updates_per_second": p.updates_per_second,
                  k + "bram__updates_per_second": p.bram_updates_per_second, k + "synth__seconds": p.seconds})
    return m


def learner_sweep(outdir, sides=SIDES, n_actions=4, liberty=None, lag=0, jobs=1, scheduler=None):
    """:func:`learner_point` for each side, into ``outdir/<side>x<side>_<n_actions>/``; writes
    ``learner_sweep.json`` (rewritten as each point finishes), ``learner_sweep.md`` and ``metrics.json``
    in ``outdir``; returns the :class:`LearnerPoint` list in the order of ``sides``. ``jobs`` 1 without
    ``scheduler``: one after the other here (:func:`~qaccel.runs.executor.run_here`); else tasks of
    :func:`~qaccel.runs.executor.run_tasks` (``jobs`` local workers, None one a core, or the cluster at
    ``scheduler``). Raises UserError for bad sides or lag before any synthesis."""
    sides = check_sides(sides)
    _check_lag(lag)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    where = outdir.resolve()
    tasks = [((side, n_actions, where / f"{side}x{side}_{n_actions}", liberty), {"lag": lag}) for side in sides]
    done = [None] * len(tasks)

    def keep(i, point):
        done[i] = point
        (outdir / "learner_sweep.json").write_text(json.dumps([asdict(p) for p in done if p is not None],
                                                              indent=1) + "\n")

    if jobs == 1 and scheduler is None:
        run_here(learner_task, tasks, label="learner sweep", on_result=keep)
    else:
        run_tasks(learner_task, tasks, scheduler=scheduler, label="learner sweep", workers=jobs, on_result=keep)
    (outdir / "learner_sweep.md").write_text(f"# {title(done)}\n\n" + learner_sweep_md(done) + "\n")
    write_metrics(outdir / "metrics.json", lsweep_metrics(done))
    return done
