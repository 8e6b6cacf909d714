"""The layout netlist: the synthesised flat OSU018 netlist written as BLIF for qflow, and the
block every instance came from.

:func:`write_blif` takes ``asic_flat_buffered.json`` of :func:`qaccel.synth.synthesize` (the
very netlist that ``asic_flat.v`` -- the STA and gate-level netlist -- is written from, with
Yosys's hierarchical cell names still in it) and writes ``TOP.blif``: one ``.gate`` line per
cell in the JSON's order. qflow names the instances of a BLIF ``TYPE_k`` (the k-th ``.gate
TYPE``, from 1: ``blif2cel.tcl``, ``blif2Verilog`` and so the DEF, the extracted SPICE and
the post-route Verilog all agree), so the same order gives every placed instance its Yosys
name and its *block* (the Amaranth submodule, :func:`qaccel.synth.block_path`), kept in
``instances.json`` for the picture and the per-block table. Nets are named after the port bit
they are (``max_steps[3]``) or ``n<bit>``.

One kind of cell is added, the layout's **clock tree**: when the clock port drives more than
:data:`CLOCK_TREE_MIN_SINKS` clock pins (the learner's 1,700 flip-flops: qrouter cannot route
that one net among the others in hours), :func:`write_blif` splits it into a tree of
:data:`CLOCK_BUFFER` cells with at most :data:`CLOCK_FANOUT` loads each, in netlist order (qflow
has no placement-aware clock tree synthesis); the tree is in the BLIF, so LVS, extraction and
the post-route timing (propagated clock) all see it. Smaller designs keep one routed clock net.
Otherwise no cell is added: a constant on a pin or a port wired straight to another port would
need a tie or feed-through cell (OSU018 has no tie cells), and none of qaccel's tops has one, so
both are refused with the name of the pin.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from ..synth import TOP_BLOCK
from ..synth.fanout import buffer_fanout

#: Block name of the buffer trees :mod:`qaccel.synth.fanout` added to the STA netlist.
FANOUT_BLOCK = "(fanout buffers)"
#: Block name, cell name prefix and cell of the layout's clock tree (module docstring).
CLOCK_BLOCK, CLOCK_PREFIX, CLOCK_BUFFER = "(clock tree)", "clock_buf_", "CLKBUF2"
#: A clock port with more sinks than this gets a clock tree of CLOCK_FANOUT loads per buffer.
CLOCK_TREE_MIN_SINKS, CLOCK_FANOUT = 512, 32


@dataclass
class LayoutNetlist:
    """What :func:`write_blif` wrote: the BLIF, the cell count, and ``instances``
    ``{qflow instance name: (Yosys cell name, cell type, block)}``."""

    blif: str
    top: str
    cells: int
    instances: dict = field(default_factory=dict)
    nets: int = 0

    def blocks(self):
        """``{block: number of instances}``."""
        out = {}
        for _, _, block in self.instances.values():
            out[block] = out.get(block, 0) + 1
        return dict(sorted(out.items()))


def cell_block(name, blocks):
    """The block of a flattened Yosys cell ``name``: the longest block path of ``blocks`` it starts
    with (``$flatten\\coord_unit.\\a_first.$abc$1$2`` -> ``coord_unit.a_first``), else the top's
    own logic (:data:`~qaccel.synth.TOP_BLOCK`); fanout buffers are :data:`FANOUT_BLOCK`."""
    if name.startswith("fanout_buf_"):
        return FANOUT_BLOCK
    if name.startswith(CLOCK_PREFIX):
        return CLOCK_BLOCK
    plain = name.removeprefix("$flatten").replace("\\", "")
    inside = [b for b in blocks if b != TOP_BLOCK and plain.startswith(b + ".")]
    return max(inside, key=len) if inside else TOP_BLOCK


def _port_bits(module):
    """``{bit: port bit name}`` and the BLIF ``.inputs`` / ``.outputs`` names, in port order."""
    names, ins, outs = {}, [], []
    for port, v in module["ports"].items():
        bits = v["bits"]
        for i, b in enumerate(bits):
            name = f"{port}[{i}]" if len(bits) > 1 else port
            if isinstance(b, str):
                raise UserError(f"layout: port bit {name} is the constant {b}: OSU018 has no tie cell "
                                "(not supported)")
            if b in names:
                raise UserError(f"layout: port bits {names[b]} and {name} are the same net: it would need "
                                "a feed-through buffer (not supported)")
            names[b] = name
            (ins if v["direction"] == "input" else outs).append(name)
    return names, ins, outs


def netlist_lines(module, top, blocks):
    """The BLIF lines of a flat Yosys JSON ``module`` and its :class:`LayoutNetlist` fields."""
    names, ins, outs = _port_bits(module)
    lines = [f"# qaccel layout netlist: {top}, flat OSU018 cells from Yosys", f".model {top}",
             ".inputs " + " ".join(ins), ".outputs " + " ".join(outs)]
    count, instances, nets = {}, {}, set(names)
    for cname, cell in module["cells"].items():
        ctype = cell["type"]
        if ctype.startswith("$"):  # $scopeinfo: hierarchy bookkeeping, no hardware
            continue
        pins = []
        for pin, bits in cell["connections"].items():
            if len(bits) != 1:
                raise UserError(f"layout: cell {cname} pin {pin} has {len(bits)} bits (expected one)")
            b = bits[0]
            if isinstance(b, str):
                raise UserError(f"layout: cell {cname} ({ctype}) pin {pin} is tied to the constant {b}: "
                                "OSU018 has no tie cell (not supported)")
            nets.add(b)
            pins.append(f"{pin}={names.get(b, f'n{b}')}")
        count[ctype] = count.get(ctype, 0) + 1
        instances[f"{ctype}_{count[ctype]}"] = (cname, ctype, cell_block(cname, blocks))
        lines.append(f".gate {ctype} " + " ".join(pins))
    lines.append(".end")
    return lines, instances, len(nets)


def clock_sinks(module, clock="clk"):
    """The number of cell pins on the ``clock`` port's net of a flat Yosys JSON ``module``."""
    bits = {b for b in module["ports"].get(clock, {}).get("bits", []) if isinstance(b, int)}
    return sum(1 for cell in module["cells"].values() if not cell["type"].startswith("$")
               for conn in cell["connections"].values() for b in conn if b in bits)


def write_blif(flat_json, top, blocks, out, lib_cells=None):
    """``flat_json`` (``asic_flat_buffered.json``) -> ``out`` (``TOP.blif``) and ``instances.json``
    beside it; return the :class:`LayoutNetlist`. ``blocks``: the design's block paths;
    ``lib_cells`` (:func:`qaccel.synth.liberty.read_liberty`) is needed for the clock tree of a
    design with more than :data:`CLOCK_TREE_MIN_SINKS` clock pins (module docstring)."""
    try:
        design = json.loads(Path(flat_json).read_text())
    except (OSError, ValueError) as err:
        raise UserError(f"layout: cannot read the synthesised netlist {flat_json} ({err})") from None
    module = design.get("modules", {}).get(top)
    if module is None:
        raise UserError(f"layout: {flat_json} has no module {top}")
    if clock_sinks(module) > CLOCK_TREE_MIN_SINKS:
        if lib_cells is None:
            raise ValueError("write_blif: a clock tree needs lib_cells")
        buffer_fanout(design, top, lib_cells, CLOCK_BUFFER, CLOCK_FANOUT, skip_ports=(), only_ports=("clk",),
                      prefix=CLOCK_PREFIX)
    lines, instances, nets = netlist_lines(module, top, blocks)
    out = Path(out)
    out.write_text("\n".join(lines) + "\n")
    (out.parent / "instances.json").write_text(json.dumps(
        {k: {"cell": c, "type": t, "block": b} for k, (c, t, b) in instances.items()}, indent=0) + "\n")
    return LayoutNetlist(blif=str(out), top=top, cells=len(instances), instances=instances, nets=nets)
