"""The complete board design: UART, host link and accelerator (:class:`BoardDesign`), and the
top a board's platform builds, with its PLL, pins and LEDs (:class:`BoardTop`).

Two clock domains (docs/board.md, "Two clocks"): ``link`` (the UART and the host link,
at the board's oscillator) and ``sync`` (the accelerator, at the PLL's output), with
:class:`gateware.link.crossing.LinkCrossing` between them. The PLL primitives are the
vendors' (``SB_PLL40_2_PAD`` on the iCE40: port A the oscillator, port B the PLL;
``EHXPLLL`` on the ECP5); :mod:`qaccel.board.pll` chooses their dividers.
"""

from amaranth.hdl import ClockDomain, ClockSignal, DomainRenamer, Elaboratable, Instance, Module, Mux, Signal
from amaranth.lib import io, wiring
from amaranth.lib.cdc import ResetSynchronizer
from amaranth.lib.wiring import In, Out

from gateware.link.host_link import HostLink
from gateware.learn.learner import QLearner
from gateware.learn.pipelined import PipelinedLearner
from gateware.link.crossing import LinkCrossing
from gateware.tops import top_class
from gateware.link.uart import UARTRx, UARTTx


class BoardDesign(wiring.Component):
    """The accelerator behind the UART host protocol (docs/uart.md): the UART and the host link in
    the ``link`` domain, the accelerator in ``sync``, a :class:`LinkCrossing` between them.

    Parameters
    ----------
    rows, cols, n_actions, value_bits, episode_bits, step_bits :
        As for :class:`~gateware.tops.thesis.QAccelerator` (built with ``trace=False``).
    clk_hz : int
        The ``link`` clock's frequency (reported by INFO).
    divisor : int
        UART clock cycles per bit: the baud rate is ``clk_hz / divisor``.
    timeout : int
        Frame time-out in ``link`` cycles.
    core_hz : int, optional
        The ``sync`` (accelerator) clock's frequency, reported by INFO (default ``clk_hz``).
    env_init, policy_init : list of int, optional
        Initial memory contents (the bitstream's), as for QAccelerator.
    arch, agents : str, int
        The inference top (:func:`gateware.tops.top_class`): ``"pipelined"`` and 1 by default.
    learn : bool
        The on-chip learner :class:`~gateware.learn.learner.QLearner` instead, with W = ``value_bits``
        and its Q memory from ``q_init`` (rows in address order; default 0).
    learner : str
        With ``learn``: ``"classic"`` (default, QLearner) or ``"pipelined"``
        (:class:`~gateware.learn.pipelined.PipelinedLearner` with its 3-stage update pipeline: exact or
        lagged by 3, its tables in block RAM).
    walls : bool
        With ``learner="pipelined"``: its walls form (docs/spec.md 11.1: 3-bit tiles, the ``r_wall`` input).
    single_port : bool
        With ``learner="pipelined"``: its single-port form (docs/spec.md 9.9; the Q table in iCE40 SPRAM).
    random_ties, random_starts : bool
        With ``learner="pipelined"``: built with random ties (docs/spec.md 11.3) and exploring starts (11.2,
        the ``random_starts`` input in LEARN_CONFIG); INFO says so (docs/uart.md).

    Members
    -------
    rx : ``In(1)``
        UART receive pin (host to board), idles high.
    tx : ``Out(1)``
        UART transmit pin (board to host), idles high.
    busy, done : ``Out(1)``
        The accelerator's ``busy`` and ``done``, for LEDs.
    """

    def __init__(self, rows, cols, n_actions, value_bits, *, episode_bits=8, step_bits=8,
                 clk_hz, divisor, timeout, core_hz=None, env_init=None, policy_init=None, arch="pipelined",
                 agents=1, learn=False, q_init=None, learner="classic", walls=False, single_port=False,
                 random_ties=False, random_starts=False):
        self.arch, self.agents, self.learn = arch, agents, learn
        if learner not in ("classic", "pipelined"):
            raise ValueError(f"BoardDesign learner: expected classic or pipelined, got {learner!r}")
        self.learner = learner if learn else None
        if (walls or single_port or random_ties or random_starts) and self.learner != "pipelined":
            raise ValueError("BoardDesign walls, single_port, random_ties, random_starts: only the pipelined "
                             "learner has these forms on the board")
        if learn and learner == "pipelined":
            self.accel = PipelinedLearner(rows, cols, n_actions, value_bits, episode_bits=episode_bits,
                                          step_bits=step_bits, env_init=env_init, q_init=q_init, trace=False,
                                          walls=walls, single_port=single_port, random_ties=random_ties,
                                          random_starts=random_starts)
        elif learn:       # the on-chip learner, value_bits its W (docs/uart.md, "The learner bitstream")
            self.accel = QLearner(rows, cols, n_actions, value_bits, episode_bits=episode_bits,
                                  step_bits=step_bits, env_init=env_init, q_init=q_init, trace=False)
        else:
            self.accel = top_class(arch, agents)(rows, cols, n_actions, value_bits, episode_bits=episode_bits,
                                                 step_bits=step_bits, env_init=env_init, policy_init=policy_init,
                                                 trace=False)
        self.link = HostLink(self.accel, clk_hz, divisor, timeout, core_hz)
        self.crossing = LinkCrossing(self.accel, "link")
        self.clk_hz, self.divisor, self.timeout = clk_hz, divisor, self.link.timeout
        self.core_hz = self.link.core_hz
        super().__init__({"rx": In(1, init=1), "tx": Out(1, init=1), "busy": Out(1), "done": Out(1)})

    def elaborate(self, platform):
        m = Module()
        to_link = DomainRenamer("link")
        urx, utx, link = UARTRx(self.divisor), UARTTx(self.divisor), self.link
        m.submodules.uart_rx, m.submodules.uart_tx, m.submodules.link = to_link(urx), to_link(utx), to_link(link)
        m.submodules.crossing = crossing = self.crossing
        m.submodules.accel = accel = self.accel
        wiring.connect(m, urx.data, link.rx)
        wiring.connect(m, link.tx, utx.data)
        wiring.connect(m, link.acc, crossing.host)
        wiring.connect(m, crossing.core, accel)
        m.d.comb += [
            urx.rx.eq(self.rx), self.tx.eq(utx.tx), link.rx_error.eq(urx.error),
            crossing.exchange.eq(link.exchange), link.waiting.eq(crossing.waiting), link.cycles.eq(crossing.cycles),
            self.busy.eq(accel.busy), self.done.eq(accel.done),
        ]
        return m


class BoardTop(Elaboratable):
    """What ``platform.build`` elaborates: the PLL, the ``link`` and ``sync`` domains and the pins.

    Parameters
    ----------
    design : BoardDesign
        Its ``link`` domain runs at the board clock, ``sync`` at ``pll.out_hz``.
    pll : :class:`qaccel.board.pll.Ice40Pll`, :class:`~qaccel.board.pll.Ecp5Pll` or
          :class:`~qaccel.board.pll.ClockDivider`, or None
        The PLL settings, or the divider of the board clock in the fabric (``sync`` at ``pll.out_hz``, the
        board clock divided by ``pll.n``); None runs ``sync`` straight from the board clock too.
    leds : (int, int)
        Indices of the ``led`` resources showing ``busy`` and ``done``.

    Both domains are held in reset until the PLL reports lock (a
    ``ResetSynchronizer`` each). The UART is the board's ``uart`` resource 0
    (``rx`` host to board, ``tx`` board to host).
    """

    def __init__(self, design, pll, leds):
        self.design, self.pll, self.leds = design, pll, leds

    def elaborate(self, platform):
        m = Module()
        m.domains.sync = ClockDomain("sync", async_reset=True)   # (a synchronous reset would join the enables)
        m.domains.link = ClockDomain("link")
        clk_name = platform.default_clk
        locked = Signal()
        if self.pll is None:
            clk = platform.request(clk_name, dir="-")
            m.submodules.clk_buf = buf = io.Buffer("i", clk)
            m.d.comb += [ClockSignal("sync").eq(buf.i), ClockSignal("link").eq(buf.i), locked.eq(1)]
        elif self.pll.family == "divider":      # the board clock divided by n in the fabric (below the PLL's least)
            clk = platform.request(clk_name, dir="-")
            m.submodules.clk_buf = buf = io.Buffer("i", clk)
            count = Signal(range(self.pll.n), reset_less=True)
            # a register's output, which nextpnr promotes to a global buffer; kept under its own name, which the
            # clock constraint names (the clock net's other names, the domain's and its users', are merged away)
            divided = Signal(reset_less=True, attrs={"keep": 1})
            m.d.comb += [ClockSignal("link").eq(buf.i), ClockSignal("sync").eq(divided), locked.eq(1)]
            m.d.link += [count.eq(Mux(count == self.pll.n - 1, 0, count + 1)),
                         divided.eq(count < self.pll.n // 2)]
            platform.add_clock_constraint(divided, self.pll.out_hz)
        elif self.pll.family == "ice40":
            clk = platform.request(clk_name, dir="-")
            p = self.pll
            m.submodules.pll = Instance(
                "SB_PLL40_2_PAD",
                p_FEEDBACK_PATH="SIMPLE", p_DIVR=p.divr, p_DIVF=p.divf, p_DIVQ=p.divq,
                p_FILTER_RANGE=p.filter_range, p_PLLOUT_SELECT_PORTB="GENCLK",
                i_PACKAGEPIN=clk.io, i_RESETB=1, i_BYPASS=0,
                o_PLLOUTGLOBALA=ClockSignal("link"), o_PLLOUTGLOBALB=ClockSignal("sync"), o_LOCK=locked)
        else:
            clk = platform.request(clk_name, dir="-")
            m.submodules.clk_buf = buf = io.Buffer("i", clk)
            m.d.comb += ClockSignal("link").eq(buf.i)
            p = self.pll
            m.submodules.pll = Instance(
                "EHXPLLL",
                a_FREQUENCY_PIN_CLKI=str(p.in_hz / 1e6), a_FREQUENCY_PIN_CLKOP=str(p.out_hz / 1e6),
                a_ICP_CURRENT="12", a_LPF_RESISTOR="8", a_MFG_ENABLE_FILTEROPAMP="1", a_MFG_GMCREF_SEL="2",
                p_PLLRST_ENA="DISABLED", p_INTFB_WAKE="DISABLED", p_STDBY_ENABLE="DISABLED",
                p_DPHASE_SOURCE="DISABLED", p_OUTDIVIDER_MUXA="DIVA", p_CLKOP_ENABLE="ENABLED",
                p_CLKI_DIV=p.clki_div, p_CLKFB_DIV=p.clkfb_div, p_CLKOP_DIV=p.clkop_div,
                p_CLKOP_CPHASE=p.clkop_cphase, p_CLKOP_FPHASE=0, p_FEEDBK_PATH="CLKOP",
                i_CLKI=buf.i, i_CLKFB=ClockSignal("sync"), i_RST=0, i_STDBY=0,
                i_PHASESEL0=0, i_PHASESEL1=0, i_PHASEDIR=1, i_PHASESTEP=1, i_PHASELOADREG=1,
                i_PLLWAKESYNC=0, i_ENCLKOP=0,
                o_CLKOP=ClockSignal("sync"), o_LOCK=locked)
        m.submodules.reset_sync = ResetSynchronizer(~locked, domain="sync")
        m.submodules.link_reset_sync = ResetSynchronizer(~locked, domain="link")

        m.submodules.design = design = self.design
        subsignals = [io for io in platform.lookup("uart", 0).ios if hasattr(io, "name")]   # rx, tx (rts, dtr)
        uart = platform.request("uart", 0, dir={io.name: "-" for io in subsignals})
        m.submodules.uart_rx = rx = io.Buffer("i", uart.rx)
        m.submodules.uart_tx = tx = io.Buffer("o", uart.tx)
        m.d.comb += [design.rx.eq(rx.i), tx.o.eq(design.tx)]
        for name, index, value in (("busy_led", self.leds[0], design.busy), ("done_led", self.leds[1], design.done)):
            m.submodules[name] = led = io.Buffer("o", platform.request("led", index, dir="-"))
            m.d.comb += led.o.eq(value)
        return m
