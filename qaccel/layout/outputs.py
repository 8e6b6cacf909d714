"""Writing a layout's files (``layout.png``, ``report.json``, ``report.md``, ``metrics.json``) and the
layout stage of ``qaccel flow`` and of the Table 3.1 sweep."""

import json
from pathlib import Path

from qaccel.report.metrics import write_metrics
from qaccel.report.flow import write_json
from .deffile import lef_macros, read_def
from .gaterun import inference_run
from .picture import draw
from .qflow import tech_file
from .report import markdown, metrics
from .stages import layout_design


def instances(outdir):
    """``{instance: (Yosys name, type, block)}`` of ``outdir/instances.json``."""
    data = json.loads((Path(outdir) / "instances.json").read_text())
    return {k: (v["cell"], v["type"], v["block"]) for k, v in data.items()}


def write_outputs(res, title):
    """The four files of a :class:`~qaccel.layout.result.LayoutResult` into its folder; return its metrics."""
    out = Path(res.outdir)
    draw(read_def(res.files["def"]), instances(out), lef_macros(tech_file("osu018_stdcells.lef")),
         out / "layout.png", title, res.blocks)
    write_json(out / "report.json", res.as_json())
    (out / "report.md").write_text(markdown(res, title) + "\n")
    m = metrics(res)
    write_metrics(out / "metrics.json", m)
    return m


def layout_stage(synth, outdir, title, grid=None, q=None, image=None, run=None, what=None):
    """Lay out ``synth`` into ``outdir`` and write its files; with ``grid``, ``q``, ``image`` (the packed
    table) and ``run`` (a RunConfig that fits the synthesised counters) the power analysis runs on that
    gate-level run. Returns ``(LayoutResult, metrics)``."""
    gate = None
    if run is not None:
        def gate(netlist, workdir):
            return inference_run(image, grid, q, run, netlist, workdir, what or f"{grid.name}, the flow's run")
    res = layout_design(synth, outdir, gate_run=gate)
    return res, write_outputs(res, title)
