"""The ``paths`` kind (docs/spec.md section 11.4) on the ``amaranth`` backend: every start as one run of
one episode on one elaborated accelerator, in one simulation, the cells from its trace port."""

from qaccel.backends.amaranth.inference import simulate_amaranth_jobs
from qaccel.backends.iverilog.paths import paths_run


def paths_amaranth(image, run, starts, progress=False):
    """``[(record, cells), ...]``, one per cell of ``starts``: the run of :func:`paths_run` from it on the
    top built from ``image`` (walls from ``image.tile_bits``), ``cells`` the (a, b) of each step taken."""
    run = paths_run(run)
    starts = [tuple(int(x) for x in cell) for cell in starts]
    traces = [[] for _ in starts]
    results = simulate_amaranth_jobs([(image, cell, run) for cell in starts], progress=progress, traces=traces,
                                     reload=False)
    return [(records[0], [(t.a, t.b) for t in trace]) for (records, _), trace in zip(results, traces)]
