"""From the synthesised netlist to a checked layout: placement, routing, DRC, LVS, parasitics,
post-route timing, power and a picture.

:func:`layout_design` takes a :class:`qaccel.synth.SynthReport` (the netlist ``qaccel synth``
reports) and runs, in ``outdir``, one module per step:

:mod:`.netlist`
    the flat netlist as BLIF (``TOP.blif``), each instance's Yosys block (``instances.json``);
:mod:`.qflow`, :mod:`.pins`
    qflow's placement (GrayWolf, rows, fill, power stripes, pins) and routing (qrouter) stages,
    the pins lengthened to the metal minimum area in between;
:mod:`.magic`
    the layout (``TOP.mag``), GDS, SPICE extraction and DRC;
:mod:`.lvs`
    netgen: the extracted netlist against the BLIF;
:mod:`.spef`, :mod:`.timing`
    qrouter's RC extraction as SPEF, OpenSTA with it (post-route Fmax);
:mod:`.gaterun`, :mod:`.vcd`, :mod:`.power`
    a gate-level run of the laid-out netlist, its switching activity, OpenSTA's power;
:mod:`.deffile`, :mod:`.picture`, :mod:`.report`
    the routed DEF read back for the figures, ``layout.png``, ``report.md`` and ``metrics.json``.

:mod:`.stages` runs them in order. Every tool's files stay in ``outdir`` (``qflow/`` is qflow's
project folder).
"""

from .result import LayoutResult, Seconds, block_table, core_box
from .stages import THESIS_MHZ, layout_design

__all__ = ["layout_design", "LayoutResult", "Seconds", "block_table", "core_box", "THESIS_MHZ"]
