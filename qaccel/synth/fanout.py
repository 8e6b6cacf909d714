"""Fanout buffer trees on the flat netlist, before static timing.

ABC's ``buffer`` limits the fanout of the gates it maps, but flip-flop outputs
and module inputs are primary inputs of ABC's network and it never buffers
those (``buffer -p`` makes no difference in Yosys 0.70's ABC). After
``memory_map`` that leaves e.g. a memory address register driving thousands of
multiplexer inputs, which OpenSTA then reports as a ~60 ns net.
:func:`buffer_fanout` splits every such net into a tree of buffers;
:func:`buffer_flat_netlist` does it to ``asic_flat_unbuffered.json`` and writes
``asic_flat.v``, the netlist of static timing and gate-level simulation.
"""

import json
import os
from dataclasses import dataclass

from .yosys import load_json, run_yosys

#: Largest fanout left on a net of the STA netlist (see :func:`buffer_fanout`).
DEFAULT_MAX_FANOUT = 8


@dataclass
class FanoutBuffers:
    """What :func:`buffer_flat_netlist` added: ``added`` cells of type ``cell`` (None: no
    buffering) for nets of more than ``max_fanout`` loads, ``area_um2`` in all."""

    cell: str | None
    max_fanout: int | None
    added: int
    area_um2: float
    note: str = ("added to the flat STA netlist only (asic_flat.v, flat_total_um2) on nets driven by "
                 "flip-flops and input ports, which ABC does not buffer")


def buffer_fanout(netlist, top, lib_cells, buffer_cell="BUFX4", max_fanout=DEFAULT_MAX_FANOUT,
                  skip_ports=("clk",), only_ports=None, prefix="fanout_buf_"):
    """Insert buffer trees on nets driven by flip-flops and input ports, in a Yosys JSON netlist.

    Every net with more than ``max_fanout`` cell inputs becomes a tree of
    ``buffer_cell`` (a :class:`~qaccel.synth.liberty.LibertyCell` name in
    ``lib_cells``) with at most ``max_fanout`` loads per net, its cells named
    ``prefix`` + net + count. Output ports stay on the original net; nets of
    ``skip_ports`` (the ideal clock) are left alone; ``only_ports`` (names)
    restricts the buffering to those ports' nets (the layout's clock tree).
    ``netlist`` (a dict from Yosys ``write_json``) is changed in place; returns
    the number of buffers added.
    """
    if max_fanout is None or max_fanout < 2:
        return 0
    b_in = lib_cells[buffer_cell].pin("input")
    b_out = lib_cells[buffer_cell].pin("output")
    mod = netlist["modules"][top]
    def port_bits(names):
        return {b for pname in names if pname in mod["ports"] for b in mod["ports"][pname]["bits"]
                if isinstance(b, int)}

    skip = port_bits(skip_ports)
    only = None if only_ports is None else port_bits(only_ports)
    sinks = {}
    max_bit = 1
    for port in mod["ports"].values():
        max_bit = max([max_bit] + [b for b in port["bits"] if isinstance(b, int)])
    for cname, cell in mod["cells"].items():
        lib_cell = lib_cells.get(cell["type"])
        dirs = lib_cell.pins if lib_cell else {}
        for pin, bits in cell["connections"].items():
            for i, b in enumerate(bits):
                if not isinstance(b, int):
                    continue
                max_bit = max(max_bit, b)
                if dirs.get(pin, cell.get("port_directions", {}).get(pin)) == "input":
                    sinks.setdefault(b, []).append((cname, pin, i))
    added = 0
    for bit, loads in sinks.items():
        if bit in skip or len(loads) <= max_fanout or (only is not None and bit not in only):
            continue
        level = loads
        while len(level) > max_fanout:
            nxt = []
            for k in range(0, len(level), max_fanout):
                max_bit += 1
                added += 1
                name = f"{prefix}{bit}_{added}"
                for cname, pin, i in level[k:k + max_fanout]:
                    mod["cells"][cname]["connections"][pin][i] = max_bit
                mod["cells"][name] = {"hide_name": 0, "type": buffer_cell, "parameters": {}, "attributes": {},
                                      "port_directions": {b_in: "input", b_out: "output"},
                                      "connections": {b_in: [bit], b_out: [max_bit]}}
                nxt.append((name, b_in, 0))
            level = nxt
    return added


def unsign(netlist):
    """Drop the signedness of every wire and port of a Yosys JSON netlist, in place.

    OpenSTA's Verilog reader rejects ``wire signed`` and ``input signed``; in a
    netlist of cell instances and plain assignments signedness means nothing.
    """
    for mod in netlist["modules"].values():
        for item in list(mod.get("netnames", {}).values()) + list(mod.get("ports", {}).values()):
            item.pop("signed", None)


def flat_script(lib):
    return f"""\
# qaccel: the flattened OSU018 netlist with fanout buffer trees -> Verilog
read_json asic_flat_buffered.json
tee -q -o stat_asic_flat.json stat -liberty {lib} -json
# drop internal named wires (the netlist keeps the flip-flops' names)
opt_clean -purge
# -simple-lhs: no assign to a concatenation, which OpenSTA's reader rejects (a net with two names)
write_verilog -noattr -noexpr -simple-lhs asic_flat.v
"""


def buffer_flat_netlist(outdir, top, lib_local, lib_cells, buffer_cell, max_fanout, clock_port, timeout):
    """``asic_flat_unbuffered.json`` -> buffer trees -> ``asic_flat.v`` (and ``stat_asic_flat.json``).

    ``buffer_cell`` missing from the library means no trees. Returns the :class:`FanoutBuffers`.
    """
    flat = load_json(os.path.join(outdir, "asic_flat_unbuffered.json"))
    unsign(flat)
    cell = buffer_cell if buffer_cell in lib_cells else None
    added = buffer_fanout(flat, top, lib_cells, cell, max_fanout, (clock_port,)) if cell else 0
    with open(os.path.join(outdir, "asic_flat_buffered.json"), "w") as f:
        json.dump(flat, f)
    del flat
    run_yosys("asic_flat.ys", flat_script(os.path.basename(lib_local)), outdir, timeout)
    return FanoutBuffers(cell=cell, max_fanout=max_fanout if cell else None, added=added,
                         area_um2=round(added * lib_cells[cell].area, 3) if cell else 0.0)
