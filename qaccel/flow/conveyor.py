"""The conveyor accelerator's synthesis (docs/spec.md 13.7): ``qaccel conveyor --synth`` and the
speed bench (``bench/conveyor_speed.py``).

:func:`synthesize_conveyor` synthesises the :class:`gateware.learn.conveyor.ConveyorLearner` of a
:class:`sw.conveyor.ConveyorConfig` (module ``conveyor_top``, as the backends name it) with
:func:`qaccel.synth.synthesize` and the fast generic ABC script (the default one takes over 20
minutes with the design's multipliers), and writes ``report.json``, ``report.md`` and
``metrics.json`` (:func:`qaccel.report.metrics.metrics_from_conveyor_synth`). Both tables are
flip-flops and multiplexers in this flow, so the design grows with the view: :func:`check_synth_size`
refuses tables over :data:`MAX_SYNTH_TABLE_BITS`.
"""

from pathlib import Path

from gateware.learn.conveyor import STEP_CYCLES, ConveyorLearner
from qaccel.backends.iverilog.conveyor import TOP
from qaccel.errors import UserError
from qaccel.report.flow import synthesis_sections, write_json
from qaccel.report.metrics import metrics_from_conveyor_synth, write_metrics
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize
from qaccel import toolchain

#: The most table bits (both tables, rows x 4 x W) synthesised as flip-flops: --view 2 on the seed's
#: 10 x 10 grid (25 + 625 rows x 4 x 16 = 41,600 bits; 42,351 flip-flops, 11.8 mm^2) takes about 10
#: minutes and 1 GB in Yosys, --view 1 (5,760 bits) about one minute; --view 3 (2,450 rows, 156,800
#: bits) would be four times the flip-flops, and the seed's full offsets (130,682 rows, 8.4 Mbit) out
#: of reach.
MAX_SYNTH_TABLE_BITS = 41_600
#: The view ``qaccel conveyor --synth`` is shown with in the docs and the bench's default (the seed's grid).
DEFAULT_SYNTH_VIEW = 2


def table_bits(cfg):
    """Bits of both tables of ``cfg``'s accelerator: (arm rows + part rows) x 4 actions x W."""
    return (cfg.arm_states + cfg.part_states) * 4 * cfg.arm.q_bits


def check_synth_size(cfg):
    """Raise :class:`~qaccel.errors.UserError` naming ``--view`` when ``cfg``'s tables are over
    :data:`MAX_SYNTH_TABLE_BITS`."""
    bits = table_bits(cfg)
    if bits > MAX_SYNTH_TABLE_BITS:
        view = "no --view (the full offsets)" if cfg.view is None else f"--view {cfg.view}"
        raise UserError(
            f"--synth with {view}: the two tables are {cfg.arm_states:,} + {cfg.part_states:,} rows x 4 x "
            f"{cfg.arm.q_bits} bits = {bits:,} bits of flip-flops, over the {MAX_SYNTH_TABLE_BITS:,} this flow "
            f"synthesises; expected a smaller --view (--view {DEFAULT_SYNTH_VIEW} on the seed's 10x10 grid) or a "
            f"smaller grid")


def synthesize_conveyor(cfg, outdir, liberty=None, clock_ns=None):
    """Synthesise ``cfg``'s accelerator into ``outdir`` (checked by :func:`check_synth_size` first);
    write ``report.json``, ``report.md`` and ``metrics.json`` there; return the
    :class:`~qaccel.synth.SynthReport`. ``liberty``, ``clock_ns`` as :func:`qaccel.synth.synthesize`."""
    check_synth_size(cfg)
    outdir = Path(outdir)
    rep = synthesize(ConveyorLearner(cfg), TOP, outdir, liberty=liberty, clock_ns=clock_ns,
                     generic_abc_script=FAST_GENERIC_ABC_SCRIPT)
    write_json(outdir / "report.json", rep)
    (outdir / "report.md").write_text(report_markdown(rep, cfg) + "\n")
    write_metrics(outdir / "metrics.json", metrics_from_conveyor_synth(rep, cfg.view, table_bits(cfg), STEP_CYCLES))
    return rep


def describe(cfg):
    """One line naming the synthesised design: grid, obstacles, view, table rows and W."""
    view = "full offsets" if cfg.view is None else f"view {cfg.view}"
    return (f"conveyor {cfg.rows}x{cfg.cols}, {len(cfg.obstacles)} obstacles, {view}: arm table {cfg.arm_states} "
            f"rows, part table {cfg.part_states:,} rows, 4 x W = {cfg.arm.q_bits} bits ({table_bits(cfg):,} bits)")


def report_markdown(rep, cfg):
    """``report.md`` of :func:`synthesize_conveyor`: the synthesis sections of :mod:`qaccel.report.flow`
    and the design's notes."""
    fmax = rep.timing.fmax_mhz if rep.timing else None
    rate = "" if fmax is None else f" ({fmax / STEP_CYCLES:.1f} M steps/s at its Fmax, worker draws apart)"
    notes = ["## Notes", "",
             f"- The conveyor accelerator (`ConveyorLearner`, docs/spec.md 13.7): {describe(cfg)}.",
             f"- A step of both agents takes {STEP_CYCLES} cycles (read, move, update){rate}; an episode's worker "
             "draws one cycle each. `bench/conveyor_speed.py` times whole runs in cycles.",
             "- Both tables are flip-flops and multiplexers (no SRAM macro in this flow), so the design grows with "
             "the view; the grid, obstacles, view and W are elaboration-time, the learning numbers run-time inputs.",
             "- Areas are OSU018 cell areas without placement, wires or pads; Fmax is OpenSTA at the typical corner "
             "with an ideal clock and no wire load.", ""]
    return "\n".join([f"# qaccel conveyor --synth: {describe(cfg)}", ""] + synthesis_sections(rep) + notes
                     + toolchain.markdown())
