"""A VCD written by ``amaranth.sim`` read back as one value per clock cycle.

pyvcd (Amaranth's own VCD writer) has a reader, but it refuses the
``$signal`` variable names Amaranth writes for anonymous signals, so the few
lines of the format needed here are read directly: the ``$scope`` /
``$var`` header and the value changes (``#time``, ``0!``, ``b1010 (``);
``x`` and ``z`` bits read as 0.

:func:`read_vcd` gives a :class:`Waves`; :meth:`Waves.cycles` samples named
signals once per clock cycle, at the end of the cycle (just before the
rising edge that ends it), when every combinational value has settled --
what a register sees at that edge.
"""

import bisect
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Waves:
    """The signals of a VCD: ``ids[name]`` the identifier code of each full dotted name
    (``bench.top.a``; a leading ``\\`` of an escaped name dropped), ``widths[id]``, and
    ``changes[id]`` as two lists, times (fs, increasing) and values."""

    ids: dict
    widths: dict
    changes: dict

    def find(self, name):
        """The full name of ``name``: itself, or the shallowest full name ending in ``.name`` (there must
        be one only at that depth: ``clk`` is the top's clock, ``step_counter.count`` the counter's count)."""
        if name in self.ids:
            return name
        hits = [n for n in self.ids if n.endswith("." + name)]
        if hits:
            depth = min(n.count(".") for n in hits)
            hits = [n for n in hits if n.count(".") == depth]
        if len(hits) != 1:
            raise KeyError(f"VCD signal {name!r}: {'not found' if not hits else 'ambiguous: ' + ', '.join(hits)}")
        return hits[0]

    def value_before(self, name, time):
        """The value of ``name`` just before ``time`` (its last change at an earlier time)."""
        times, values = self.changes[self.ids[self.find(name)]]
        i = bisect.bisect_left(times, time) - 1
        return values[i] if i >= 0 else 0

    def rising_edges(self, clock):
        """Times of the rising edges of the 1-bit signal ``clock``."""
        times, values = self.changes[self.ids[self.find(clock)]]
        return [t for i, (t, v) in enumerate(zip(times, values)) if v == 1 and (i == 0 or values[i - 1] == 0)]

    def cycles(self, names, clock="clk"):
        """``{name: [value in cycle 0, 1, ...]}``: cycle k is the one that rising edge k ends, sampled
        just before that edge (edge 0 is the first rising edge of the file)."""
        edges = self.rising_edges(clock)
        return {name: [self.value_before(name, t) for t in edges] for name in names}


#: Unknown and high-impedance bits read as 0.
UNKNOWN = str.maketrans("xzXZ", "0000")


def read_vcd(path):
    """The :class:`Waves` of the VCD file ``path``."""
    ids, widths, changes = {}, {}, {}
    scope = []
    time = 0
    with open(Path(path)) as f:
        in_header = True
        for line in f:
            words = line.split()
            if not words:
                continue
            if in_header:
                if words[0] == "$scope":
                    scope.append(words[2])
                elif words[0] == "$upscope":
                    scope.pop()
                elif words[0] == "$var":
                    width, code, name = int(words[2]), words[3], words[4].lstrip("\\")
                    ids[".".join(scope + [name])] = code
                    widths[code] = width
                    changes.setdefault(code, ([], []))
                elif words[0] == "$enddefinitions":
                    in_header = False
                continue
            head = words[0][0]           # one change per line: "#time", "0code", "b1010 code"
            if head == "#":
                time = int(words[0][1:])
            elif head in "bB":
                bits = words[0][1:].translate(UNKNOWN)
                _change(changes, words[1], time, int(bits, 2) if bits else 0)
            elif head in "01xzXZ":
                _change(changes, words[0][1:], time, 1 if head == "1" else 0)
            # "$dumpvars", "$end", "$comment" and real values ("r...") carry nothing needed here
    return Waves(ids, widths, changes)


def _change(changes, code, time, value):
    times, values = changes[code]
    if times and times[-1] == time:        # a later change at the same time wins
        values[-1] = value
    else:
        times.append(time)
        values.append(value)
