"""A serial I/O wrapper: any component's ports reached through three pins.

The FPGA flow (:mod:`qaccel.synth.fpga`) puts a design behind this wrapper
when its ports need more pins than the package has (the iCE40 UP5K in the
SG48 package has 39 user pins; the accelerator's ports need about 100), so
that the design can be placed and routed and its LUTs, flip-flops and Fmax
measured. It is a measurement harness, not part of the accelerator.
"""

from amaranth.hdl import Cat, Module, Signal, Value
from amaranth.lib import wiring
from amaranth.lib.wiring import In, Out


def port_values(component):
    """``(inputs, outputs)``: the Values of ``component``'s signature members, in
    ``signature.flatten`` order (a ``data.View``, e.g. a stream payload, as its Value)."""
    ins, outs = [], []
    for _path, member, value in component.signature.flatten(component):
        (ins if member.flow == wiring.In else outs).append(Value.cast(value))
    return ins, outs


class SerialIO(wiring.Component):
    """``core`` (a ``wiring.Component``, submodule ``core``) behind two shift registers.

    Parameters
    ----------
    core : wiring.Component
        The wrapped design. It runs in the wrapper's ``sync`` domain (same
        ``clk`` and ``rst``).

    Members
    -------
    sin : ``In(1)``
        Serial input. At every clock edge the input register ``sr_in``
        (``in_bits`` wide, no reset) shifts up by one and takes ``sin`` into
        bit 0. The core's inputs are wired to ``sr_in``, the first input port
        of ``core.signature.flatten`` at the lowest bits. To apply a set of
        input values shift in ``in_bits`` bits, most significant bit of the
        last port first; the core sees every intermediate value while the
        bits move (there is no hold register), so hold it in reset or idle
        meanwhile.
    load : ``In(1)``
        Output capture. At a clock edge with ``load`` = 1 the output register
        ``sr_out`` (``out_bits`` wide, no reset) takes all the core's outputs,
        the first output port at the lowest bits; with ``load`` = 0 it shifts
        down by one.
    sout : ``Out(1)``
        Serial output: ``sr_out[0]``. After a capture edge it shows output bit
        0, and bit k after k more edges with ``load`` = 0.

    Attributes
    ----------
    in_bits, out_bits : int
        Widths of the two shift registers (the core's input and output port bits).
    flip_flops : int
        ``in_bits + out_bits``: the wrapper's own flip-flops.

    Both registers carry the ``keep`` attribute so that synthesis neither merges
    them into the core nor removes them.
    """

    sin: In(1)
    load: In(1)
    sout: Out(1)

    def __init__(self, core):
        self.core = core
        self._ins, self._outs = port_values(core)
        self.in_bits = sum(len(v) for v in self._ins)
        self.out_bits = sum(len(v) for v in self._outs)
        self.flip_flops = self.in_bits + self.out_bits
        super().__init__()

    def elaborate(self, platform):
        m = Module()
        m.submodules.core = self.core
        if self.in_bits:
            sr_in = Signal(self.in_bits, name="sr_in", reset_less=True, attrs={"keep": 1})
            m.d.sync += sr_in.eq(Cat(self.sin, sr_in[:-1]) if self.in_bits > 1 else self.sin)
            pos = 0
            for v in self._ins:
                m.d.comb += v.eq(sr_in[pos:pos + len(v)])
                pos += len(v)
        if self.out_bits:
            sr_out = Signal(self.out_bits, name="sr_out", reset_less=True, attrs={"keep": 1})
            with m.If(self.load):
                m.d.sync += sr_out.eq(Cat(*self._outs))
            with m.Else():
                m.d.sync += sr_out.eq(sr_out >> 1)
            m.d.comb += self.sout.eq(sr_out[0])
        return m
