"""The figures of :mod:`qaccel.report.ecc`: the inference top synthesised under each memory code, and the
short fault campaign of ``qaccel flow --ecc`` (docs/spec.md section 10)."""

from dataclasses import replace
from pathlib import Path

from qaccel import ecc as code
from qaccel.report.ecc import EccCost, inference_words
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


def flow_campaigns(grid, q, image, arch="thesis", upsets=None, workdir=None):
    """The flow's fault campaign on its map and table (Verilator): every code, ``upsets[bits]`` upsets of
    1 and 2 bits (default :data:`FLOW_UPSETS`), slippery runs with epsilon 0.1. Returns the
    :class:`qaccel.runs.faults.Campaign` list."""
    upsets = FLOW_UPSETS if upsets is None else upsets
    base = RunConfig.make(FLOW_CAMPAIGN_EPISODES, FLOW_CAMPAIGN_STEPS, FLOW_CAMPAIGN_EPSILON, slippery=True, arch=arch)
    wants = reference(grid, q, base, max(upsets.values()))
    out = []
    for mode in code.MODES:
        for bits, n in sorted(upsets.items()):
            out.append(campaign(grid, q, image, replace(base, ecc=mode), n, bits=bits, wants=wants,
                                workdir=None if workdir is None else Path(workdir) / f"{mode}_{bits}"))
    return out
