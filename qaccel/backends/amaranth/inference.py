"""The ``amaranth`` backend: the gateware top (:class:`gateware.QAccelerator`) in ``amaranth.sim``.

Entry points
------------
:func:`simulate_amaranth` ``(image, start, run, vcd=None, progress=False, ready=None, trace=None)``
    One run on a freshly elaborated accelerator whose SRAMs are initialised
    from ``image``. Returns ``(records, cycles)``. This is what
    ``qaccel sim --backend amaranth`` calls.
:func:`simulate_amaranth_jobs` ``(jobs, vcd=None, progress=False, ready=None, traces=None, load_first=False)``
    Several runs on *one* elaborated design: ``jobs`` is a list of
    ``(image, start, run)``; the design is built from the first image, and
    before every later job both SRAMs are rewritten through the accelerator's
    write ports (:func:`load_image`; not with ``reload=False``, when every job runs the first
    image). All images must have the same geometry,
    number of actions and value width. Returns a list of ``(records, cycles)``.
:func:`load_image`, :func:`run_job`
    The two async testbench steps the functions above are made of, for
    testbenches of one's own (``ctx`` is an ``amaranth.sim`` testbench context).

``cycles``
----------
The number of clock cycles from start to done: if cycle 0 is the cycle in
which ``start`` is 1 (sampled at the clock edge that ends it), ``cycles`` is
the index of the first later cycle in which ``done`` is 1. With a consumer
that is always ready, ``cycles = total steps + 2`` (1 cycle from the start
edge to the first step, one step per cycle, 1 cycle for the last record to
be taken), and with exploring starts (``run.starts`` random, docs/spec.md section 11.2) one more per
draw. Loading an image (``depth`` cycles) is not counted.

A run with exploring starts builds the top with ``random_starts=True`` and drives its input
``random_starts``; ``start`` is then the fallback cell (:func:`qaccel.backends.tops.run_start`). An
image of a map with walls (``tile_bits`` 3) builds the top with walls (docs/spec.md section 11.1).

``ready``
---------
The consumer's ``results.ready`` per cycle (cycle numbers as for ``cycles``):
None (always ready), a callable ``ready(cycle) -> bool``, a float ``p`` in
(0, 1] (ready with probability ``p``, from a fixed-seed generator, so runs are
reproducible), or a sequence of bools repeated cyclically.

``trace``
---------
A list that receives one :class:`TraceStep` ``(episode, step, a, b, action,
tile, chosen)`` per step taken, read from the accelerator's trace port; the fields
are those of :class:`sw.model.Step`.

``status``
----------
With a memory code (``run.ecc``, docs/spec.md section 10), a dict that receives the
accelerator's ``ecc_corrected``, ``ecc_detected`` and ``ecc_error`` outputs at ``done``
(keys ``corrected``, ``detected``, ``error``).
"""

import random
import sys
from typing import NamedTuple

from amaranth.sim import Simulator
from tqdm import tqdm

from gateware import top_class

from qaccel.backends.tops import check_top
from qaccel.record import by_agent, decode
from qaccel.runconfig import RunConfig
from qaccel.tiles import WALL_TILE_BITS, Tile

#: Simulated clock period (100 MHz); only the VCD time axis depends on it.
CLOCK_PERIOD = 10e-9


class TraceStep(NamedTuple):
    """One step from the trace port: position after the move, executed action, tile under the agent,
    and the action chosen before the slip."""

    episode: int
    step: int
    a: int
    b: int
    action: int
    tile: Tile
    chosen: int


def build(image, episode_bits=8, step_bits=8, trace=True, dynamic=True, arch="thesis", agents=1, ecc="none",
          random_starts=False):
    """The accelerator for ``image`` (a :class:`qaccel.pack.Image`), SRAMs initialised from it;
    ``dynamic=False`` leaves out the PRNG, epsilon-greedy and slip blocks; ``arch`` picks the top
    (:data:`gateware.TOPS`), ``ecc`` the code of its memories (docs/spec.md section 10),
    ``random_starts`` adds exploring starts (section 11.2); walls come from ``image.tile_bits``.
    :class:`~qaccel.errors.UserError` when the top of ``arch`` lacks walls or exploring starts."""
    check_top(arch, agents, image.tile_bits == WALL_TILE_BITS, random_starts)
    options = {} if ecc == "none" else {"ecc": ecc}
    if random_starts:
        options["random_starts"] = True
    return top_class(arch, agents).from_image(image, episode_bits=episode_bits, step_bits=step_bits, trace=trace,
                                   dynamic=dynamic, **options)


def run_simulation(dut, testbench, vcd=None):
    """Simulate ``dut`` with one clock of :data:`CLOCK_PERIOD` and the async ``testbench`` until it
    returns; with ``vcd`` a path, the waveforms are written there."""
    sim = Simulator(dut)
    sim.add_clock(CLOCK_PERIOD)
    sim.add_testbench(testbench)
    if vcd:
        with sim.write_vcd(str(vcd)):
            sim.run()
    else:
        sim.run()


def drive_ready(ctx, ready, ready_fn, edge):
    """Set the consumer's ``ready`` signal for cycle ``edge`` from ``ready_fn`` (None: always ready,
    left as it is); returns 1 if the consumer stalls in that cycle, else 0."""
    if ready_fn is None:
        return 0
    r = int(bool(ready_fn(edge)))
    ctx.set(ready, r)
    return 1 - r


def ready_function(ready):
    if ready is None:
        return None
    if callable(ready):
        return ready
    if isinstance(ready, float):
        if not 0.0 < ready <= 1.0:
            raise ValueError(f"ready probability {ready}: expected 0 < p <= 1")
        rng = random.Random(0)
        return lambda cycle: rng.random() < ready
    seq = [bool(x) for x in ready]
    if not any(seq):
        raise ValueError("ready pattern is never ready")
    return lambda cycle: seq[cycle % len(seq)]


def _check_fits(dut, start, run):
    if run.episodes >= 1 << dut.episode_bits or run.max_steps >= 1 << dut.step_bits:
        raise ValueError(f"run of {run.episodes} episodes x {run.max_steps} steps does not fit the "
                         f"{dut.episode_bits}/{dut.step_bits}-bit counters")
    a, b = start
    if not (0 <= a < dut.rows and 0 <= b < dut.cols):
        raise ValueError(f"start {start} outside the {dut.rows}x{dut.cols} grid")


async def load_image(ctx, dut, image):
    """Write all of ``image.env`` and ``image.policy`` through the write ports.

    One address per cycle, both SRAMs in parallel: ``image.memmap.depth``
    cycles. The accelerator must be idle (writes while busy are dropped).
    """
    if (image.memmap != dut.memmap or image.n_actions != dut.n_actions
            or image.value_bits != dut.value_bits):
        raise ValueError(f"image {image.memmap.rows}x{image.memmap.cols}, {image.n_actions} actions, "
                         f"V={image.value_bits} does not fit the accelerator {dut.rows}x{dut.cols}, "
                         f"{dut.n_actions} actions, V={dut.value_bits}")
    if image.tile_bits == WALL_TILE_BITS and not getattr(dut, "walls", False):
        raise ValueError("an image with walls (3-bit tiles) does not fit an accelerator built without walls")
    ctx.set(dut.env_wr.en, 1)
    ctx.set(dut.policy_wr.en, 1)
    for addr, (e, p) in enumerate(zip(image.env, image.policy)):
        ctx.set(dut.env_wr.addr, addr)
        ctx.set(dut.env_wr.data, int(e))
        ctx.set(dut.policy_wr.addr, addr)
        ctx.set(dut.policy_wr.data, int(p))
        await ctx.tick()
    ctx.set(dut.env_wr.en, 0)
    ctx.set(dut.policy_wr.en, 0)


async def run_job(ctx, dut, start, run, ready=None, trace=None, progress=None, status=None, before_cycle=None):
    """Configure ``dut``, pulse ``start``, drain the result stream until ``done``.

    ``run`` is a :class:`qaccel.runconfig.RunConfig`, ``start`` ``(a, b)``;
    ``ready``/``trace``/``status`` as in the module docstring; ``progress`` an optional
    tqdm bar advanced once per record; ``before_cycle(ctx, cycle)``, if given, is called at
    the start of every cycle (before its clock edge; cycle 0 has ``start`` = 1), where the fault
    campaign flips stored words. Returns ``(records, cycles)``.
    The accelerator must be idle; it is idle again on return.
    """
    _check_fits(dut, start, run)
    ready_fn = ready_function(ready)

    ctx.set(dut.episodes, run.episodes)
    ctx.set(dut.max_steps, run.max_steps)
    ctx.set(dut.start_a, start[0])
    ctx.set(dut.start_b, start[1])
    ctx.set(dut.epsilon, run.epsilon)
    ctx.set(dut.seed, run.seed)
    ctx.set(dut.slippery, int(run.slippery))
    if getattr(dut, "has_random_starts", False):
        ctx.set(dut.random_starts, int(run.starts == "random"))
    ctx.set(dut.results.ready, 1 if ready_fn is None else int(bool(ready_fn(0))))
    ctx.set(dut.start, 1)
    if before_cycle is not None:
        before_cycle(ctx, 0)
    await ctx.tick()                                   # edge 0 samples start
    ctx.set(dut.start, 0)
    ecc = getattr(dut, "ecc", "none") != "none"

    sampled = [dut.done, dut.results.valid, dut.results.ready, dut.results.payload.as_value()]
    if trace is not None:
        tr = dut.trace
        sampled += [tr.valid, tr.episode, tr.step, tr.a, tr.b, tr.action, tr.tile, tr.chosen]
    tick = ctx.tick().sample(*sampled)

    records = []
    stalls = 0
    limit = 2 * run.episodes * (run.max_steps + 16) + 32    # cycles a run may take without stalls (and draws)
    edge = 0
    while True:
        edge += 1
        stalls += drive_ready(ctx, dut.results.ready, ready_fn, edge)
        if before_cycle is not None:
            before_cycle(ctx, edge)
        _, _, done, valid, rdy, payload, *tv = await tick
        # The sampled values are those of cycle `edge` (the cycle this edge ends).
        if done:
            cycles = edge
            break
        if valid and rdy:
            records.append(decode(payload, dut.episode_bits, dut.step_bits, dut.AGENT_BITS, ecc=ecc))
            if progress is not None:
                progress.update(1)
        if tv and tv[0]:
            trace.append(TraceStep(tv[1], tv[2], tv[3], tv[4], tv[5], Tile(tv[6]), tv[7]))
        if edge > limit + stalls:
            raise RuntimeError(f"amaranth simulation: no done after {edge} cycles "
                               f"({len(records)} of {run.episodes * run.agents} records)")
    if len(records) != run.episodes * run.agents:
        raise RuntimeError(f"amaranth simulation: {len(records)} records for {run.episodes} episodes")
    if status is not None and ecc:
        status.update(corrected=ctx.get(dut.ecc_corrected), detected=ctx.get(dut.ecc_detected),
                      error=ctx.get(dut.ecc_error))
    return by_agent(records), cycles


def simulate_amaranth_jobs(jobs, vcd=None, progress=False, ready=None, traces=None, load_first=False,
                           dynamic=True, statuses=None, reload=True):
    """Run several ``(image, start, run)`` jobs, in order, on one elaborated accelerator.

    The design is built from the first job's image with counters wide enough
    for every job's ``run``; each later job's image (and the first one's too
    with ``load_first``) is written through the write ports before its run.
    ``traces``, if given, is a list of lists (or None), one per job; ``statuses`` likewise a list of
    dicts (or None) for the ECC status of each job; ``reload=False`` runs every job on the first
    job's image as loaded (no rewrite between jobs). A job with exploring starts (``run.starts``
    random) builds the design with them.
    Returns a list of ``(records, cycles)``, one per job.
    """
    jobs = list(jobs)
    if not jobs:
        return []
    if traces is not None and len(traces) != len(jobs):
        raise ValueError(f"{len(traces)} trace lists for {len(jobs)} jobs")
    episode_bits = max(r.episode_bits for _, _, r in jobs)
    step_bits = max(r.step_bits for _, _, r in jobs)
    archs = {(r.arch, r.agents, r.ecc) for _, _, r in jobs}
    if len(archs) != 1:
        raise ValueError(f"jobs for several architectures or codes {sorted(archs)}: one design runs them all")
    arch, agents, ecc = archs.pop()
    dut = build(jobs[0][0], episode_bits, step_bits, trace=agents == 1, dynamic=dynamic, arch=arch, agents=agents,
                ecc=ecc, random_starts=any(r.starts == "random" for _, _, r in jobs))
    out = []
    bar = None
    if progress:
        bar = tqdm(total=sum(r.episodes for _, _, r in jobs), unit="episode",
                   file=sys.stderr, desc="amaranth sim")

    async def testbench(ctx):
        for i, (image, start, run) in enumerate(jobs):
            if (i > 0 and reload) or load_first:
                await load_image(ctx, dut, image)
            out.append(await run_job(ctx, dut, start, run, ready,
                                     None if traces is None else traces[i], bar,
                                     None if statuses is None else statuses[i]))

    try:
        run_simulation(dut, testbench, vcd)
    finally:
        if bar is not None:
            bar.close()
    return out


def simulate_amaranth(image, start, run, vcd=None, progress=False, ready=None, trace=None, status=None):
    """Run ``run`` (a :class:`~qaccel.runconfig.RunConfig`) from ``start`` = (a, b) on the
    accelerator built from ``image``; return ``(records, cycles)`` (see the module docstring)."""
    if not isinstance(run, RunConfig):
        raise TypeError(f"run: expected a qaccel.runconfig.RunConfig, got {type(run).__name__}")
    traces = None if trace is None else [trace]
    [(records, cycles)] = simulate_amaranth_jobs([(image, tuple(start), run)], vcd=vcd,
                                                 progress=progress, ready=ready, traces=traces,
                                                 statuses=None if status is None else [status])
    return records, cycles
