"""The figures of :mod:`qaccel.report.ecc`: the inference top synthesised under each memory code, and the
short fault campaign of ``qaccel flow --ecc`` (docs/spec.md section 10)."""

from dataclasses import replace
from pathlib import Path

from qaccel import ecc as code
from qaccel.backends.verilator.build import cache_root
from qaccel.report.ecc import EccCost, inference_words
from qaccel.runs.executor import run_here, run_tasks
from qaccel.runs.faults import campaign, reference
from qaccel.runconfig import RunConfig
from qaccel.synth import synthesize
from qaccel.backends.verilog import TOP, build_top


def inference_costs(image, widths, outdir, liberty=None, modes=code.MODES, done=None):
    """:class:`EccCost` of the inference top of ``image`` (``widths``: a RunConfig, its arch) under each of
    ``modes``, synthesised (ASIC only) into ``outdir/synth_ecc_MODE`` unless ``done`` (mode -> SynthReport)
    has it already."""
    done = dict(done or {})
    out = []
    for mode in modes:
        rep = done.get(mode) or synthesize(build_top(image, replace(widths, ecc=mode)), TOP,
                                           Path(outdir) / f"synth_ecc_{mode}", liberty=liberty)
        out.append(EccCost.of(mode, rep, inference_words(image)))
    return out


#: The flow's campaign (qaccel flow --ecc): upsets per code and flip count, and its runs.
FLOW_UPSETS = {1: 1000, 2: 200}
FLOW_CAMPAIGN_EPISODES, FLOW_CAMPAIGN_STEPS, FLOW_CAMPAIGN_EPSILON = 10, 100, 6554


def campaign_task(task):
    """:func:`qaccel.runs.faults.campaign` of one ``task``, a tuple ``(ecc, bits, upsets, grid, q, image,
    run, wants, workdir, cache)`` (``ecc`` is ``run.ecc``, first so that a failure's message names it):
    the one-argument, module-level form :func:`~qaccel.runs.executor.run_tasks` calls."""
    _ecc, bits, upsets, grid, q, image, run, wants, workdir, cache = task
    return campaign(grid, q, image, run, upsets, bits=bits, wants=wants, workdir=workdir, cache=cache)


def flow_campaigns(grid, q, image, arch="thesis", upsets=None, workdir=None, jobs=None, cache=None):
    """The flow's fault campaign on its map and table (Verilator): every code, ``upsets[bits]`` upsets of
    1 and 2 bits (default :data:`FLOW_UPSETS`), slippery runs with epsilon 0.1. Each (code, bits) is a
    task of :func:`~qaccel.runs.executor.run_tasks` on a local Dask cluster of ``jobs`` workers (None:
    one per core; 1: one after the other in this process), the results the same either way;
    ``cache`` the Verilator build cache (None: its default, as this process resolves it), shared by the
    workers. Returns the
    :class:`qaccel.runs.faults.Campaign` list, codes in :data:`qaccel.ecc.MODES` order, then bits."""
    upsets = FLOW_UPSETS if upsets is None else upsets
    base = RunConfig.make(FLOW_CAMPAIGN_EPISODES, FLOW_CAMPAIGN_STEPS, FLOW_CAMPAIGN_EPSILON, slippery=True, arch=arch)
    wants = reference(grid, q, base, max(upsets.values()))
    cache = cache_root(cache)    # resolved here: every worker uses this process's folder
    tasks = [(mode, bits, n, grid, q, image, replace(base, ecc=mode), wants[:n],
              None if workdir is None else Path(workdir).resolve() / f"{mode}_{bits}", cache)
             for mode in code.MODES for bits, n in sorted(upsets.items())]
    if jobs == 1:
        return run_here(campaign_task, tasks, label="fault campaigns")
    return run_tasks(campaign_task, tasks, label="fault campaigns", workers=jobs)
