"""Switching activity per net from the VCD of a gate-level run.

The gate-level testbench (:mod:`qaccel.backends.verilog`, :mod:`qaccel.backends.iverilog.learner`) runs the netlist
under Icarus with a second top module, :func:`dump_module`, that starts dumping the nets of the
design's own scope (``$dumpvars(1, TB.dut)``: its wires and ports, not the cell models' insides)
on the rise of ``start`` and stops counting at the rise of ``done``: the window is exactly the
run, without the reset and the loading of the memories.

:func:`activity` reads the VCD once, line by line (a VCD of a 1,000-episode run is tens of
megabytes), and returns per net bit: the transitions in the window, and the fraction of the
window it was 1 (its duty). Transitions per clock cycle -- OpenSTA's ``activity`` -- are
``transitions / cycles``, the cycles being the rising edges of the design's clock in the window.
Icarus runs the cell models with zero delay (no ``-gspecify``), so the counts are functional
transitions: glitches are not seen, as in any zero-delay activity estimate.
"""

import re
from dataclasses import dataclass, field

from ..errors import UserError


def dump_module(tb, vcd="activity.vcd", dut="dut"):
    """Verilog of the extra top that dumps ``TB.dut`` during the run."""
    return f"""// qaccel.layout.vcd: dump the design's nets from start to done
module qaccel_vcd;
  initial begin
    $dumpfile("{vcd}");
    @(posedge {tb}.start);
    $dumpvars(1, {tb}.{dut});
    @(posedge {tb}.done);
    #1 $dumpflush;
  end
endmodule
"""


@dataclass
class Activity:
    """Per net bit (``name`` or ``name[i]`` as in the netlist): ``toggles`` in the window and
    ``duty`` (fraction of the window at 1); ``cycles`` = clock rising edges in the window;
    ``start_ps`` / ``end_ps`` the window (VCD time units, ``timescale``)."""

    cycles: int
    start: int
    end: int
    timescale: str
    toggles: dict = field(default_factory=dict)
    duty: dict = field(default_factory=dict)

    def per_cycle(self, net):
        """Transitions per clock cycle of ``net`` (OpenSTA's activity)."""
        return self.toggles.get(net, 0) / self.cycles if self.cycles else 0.0


def _vars(header):
    """``{id: [bit names, MSB first]}`` of the variables of the dumped scope (aliases: one id, the
    names of the first)."""
    out = {}
    for m in re.finditer(r"\$var\s+\w+\s+(\d+)\s+(\S+)\s+(\S+)(?:\s+\[(\d+)(?::(\d+))?\])?\s+\$end", header):
        width, code, name = int(m.group(1)), m.group(2), m.group(3).lstrip("\\")
        if width == 1:
            bits = [name if m.group(4) is None else f"{name}[{m.group(4)}]"]
        else:
            msb = int(m.group(4)) if m.group(4) is not None else width - 1
            lsb = int(m.group(5)) if m.group(5) is not None else 0
            step = -1 if msb >= lsb else 1
            bits = [f"{name}[{i}]" for i in range(msb, lsb + step, step)]
        out.setdefault(code, bits)
    return out


def _extend(v, width):
    """A VCD vector value left-extended to ``width`` (0 for a 0/1 leading bit, else x/z)."""
    if len(v) >= width:
        return v[-width:]
    return v.rjust(width, "0" if v[0] in "01" else v[0])


class _Signal:
    __slots__ = ("width", "value", "since", "toggles", "high")

    def __init__(self, width):
        self.width, self.value, self.since = width, None, 0
        self.toggles, self.high = [0] * width, [0] * width

    def change(self, v, t):
        v = v if self.width == 1 else _extend(v, self.width)
        old = self.value
        if old is not None:
            dt = t - self.since
            for i in range(self.width):
                a, b = old[i], v[i]
                if a == "1":
                    self.high[i] += dt
                if a != b and a in "01" and b in "01":
                    self.toggles[i] += 1
        self.value, self.since = v, t
        return old


def activity(path, clock="clk", done="done"):
    """The :class:`Activity` of the VCD at ``path`` (from :func:`dump_module`)."""
    try:
        f = open(path, errors="replace")
    except OSError as err:
        raise UserError(f"cannot read the VCD {path} ({err.strerror})") from None
    with f:
        header = []
        for line in f:
            header.append(line)
            if "$enddefinitions" in line:
                break
        head = "".join(header)
        ts = re.search(r"\$timescale\s*(.*?)\s*\$end", head, re.S)
        names = _vars(head)
        sig = {code: _Signal(len(bits)) for code, bits in names.items()}
        clk = next((c for c, b in names.items() if b == [clock]), None)
        dn = next((c for c, b in names.items() if b == [done]), None)
        if clk is None or dn is None:
            raise UserError(f"{path}: no {clock} or {done} signal in the dumped scope")
        t, start, end, cycles = 0, None, None, 0
        for line in f:
            c = line[:1]
            if c == "#":
                t = int(line[1:])
                if end is not None and t > end:
                    break
                if start is None:
                    start = t
                continue
            if c in ("0", "1", "x", "z", "X", "Z"):
                code, v = line[1:].strip(), c.lower()
            elif c in ("b", "B"):
                v, _, code = line[1:].partition(" ")
                code, v = code.strip(), v.lower()
            else:
                continue  # $dumpvars, $end, $comment
            s = sig.get(code)
            if s is None:
                continue
            old = s.change(v, t)
            if code == clk and v == "1" and old == "0":
                cycles += 1
            elif code == dn and v == "1" and end is None:
                end = t
    if start is None or end is None:
        raise UserError(f"{path}: the run's window (start ... done) is not in the VCD")
    out = Activity(cycles=cycles, start=start, end=end, timescale=ts.group(1).strip() if ts else "")
    span = end - start
    for code, bits in names.items():
        s = sig[code]
        if s.value is not None:
            s.change(s.value, end)  # close the last interval
        for i, name in enumerate(bits):
            out.toggles[name] = s.toggles[i]
            out.duty[name] = s.high[i] / span if span else 0.0
    return out
