"""What the inference tops share (docs/spec.md sections 4-6): the record layout, the trace port's
signature, the block factories of the thesis top (:class:`Blocks`) and the write ports with the
``busy``/``done``/``wr_ignored`` outputs. :mod:`gateware.tops.thesis` re-exports them."""

from collections.abc import Callable
from dataclasses import dataclass

from amaranth.lib import wiring
from amaranth.lib.wiring import Out

from qaccel import record
from qaccel.actions import action_set
from qaccel.memmap import MemMap

from gateware.blocks.action_sram import ActionSRAM
from gateware.blocks.comparator import EqualityComparator
from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.counters import DEFAULT_COUNTER_BITS, EpisodeCounter, StepCounter
from gateware.blocks.env_sram import TILE_BITS, EnvSRAM
from gateware.blocks.epsilon_greedy import EpsilonGreedy
from gateware.blocks.prng import PRNG
from gateware.blocks.slip import Slip
from gateware.blocks.start_draw import StartDraw


def record_layout(episode_bits=DEFAULT_COUNTER_BITS, step_bits=DEFAULT_COUNTER_BITS, ecc=False):
    """The docs/spec.md section 5 record as a struct layout: :func:`qaccel.record.layout`."""
    return record.layout(episode_bits, step_bits, ecc=ecc)


def trace_signature(rows, cols, n_actions, episode_bits=DEFAULT_COUNTER_BITS,
                    step_bits=DEFAULT_COUNTER_BITS):
    """The per-step debug outputs (all ``Out``), see :class:`~gateware.tops.thesis.QAccelerator`."""
    mm = MemMap(rows, cols)
    return wiring.Signature({
        "valid": Out(1),
        "episode": Out(episode_bits),
        "step": Out(step_bits),
        "a": Out(mm.row_bits),
        "b": Out(mm.col_bits),
        "action": Out(action_set(n_actions).bits),
        "tile": Out(TILE_BITS),
        "chosen": Out(action_set(n_actions).bits),
    })


@dataclass(frozen=True)
class Blocks:
    """The classes (or any factories) :class:`~gateware.tops.thesis.QAccelerator` builds its thesis blocks with.

    A verification hook: the default is the real blocks, and a test or a formal
    harness builds the top with one block replaced by passing, say,
    ``Blocks(coord_unit=MyCoordUnit)`` (``dataclasses.replace`` works too).
    There is one field per block instance of the top, named as its submodule;
    each is called with the arguments of the real class and must return a
    component with the real class's signature:

    ====================  =================================================
    field                 called as
    ====================  =================================================
    ``env_sram``          ``EnvSRAM(rows, cols, env_init)``
    ``action_sram``       ``ActionSRAM(rows, cols, n_actions, value_bits, policy_init)``
    ``prng``              ``PRNG()`` (only with ``dynamic=True``, as the next two, or ``random_starts=True``)
    ``policy``            ``EpsilonGreedy(n_actions)``
    ``slip``              ``Slip(n_actions)``
    ``coord_unit``        ``CoordUnit(rows, cols, n_actions)``
    ``step_counter``      ``StepCounter(step_bits)``
    ``episode_counter``   ``EpisodeCounter(episode_bits)``
    ``cmp_obstacle``      ``EqualityComparator(TILE_BITS)``: tile == O
    ``cmp_goal``          ``EqualityComparator(TILE_BITS)``: tile == E
    ``cmp_step_limit``    ``EqualityComparator(step_bits)``: next step == max_steps
    ``cmp_last_episode``  ``EqualityComparator(episode_bits)``: next episode == episodes
    ``start_draw``        ``StartDraw(rows, cols)`` (only with ``random_starts=True``)
    ====================  =================================================

    With ``walls=True`` ``env_sram`` gets the keyword ``tile_bits=3`` too.
    """

    env_sram: Callable = EnvSRAM
    action_sram: Callable = ActionSRAM
    prng: Callable = PRNG
    policy: Callable = EpsilonGreedy
    slip: Callable = Slip
    coord_unit: Callable = CoordUnit
    step_counter: Callable = StepCounter
    episode_counter: Callable = EpisodeCounter
    cmp_obstacle: Callable = EqualityComparator
    cmp_goal: Callable = EqualityComparator
    cmp_step_limit: Callable = EqualityComparator
    cmp_last_episode: Callable = EqualityComparator
    start_draw: Callable = StartDraw


def drive_write_ports_and_status(m, top, env, act, busy, started, wr_ignored, accept=None):
    """Add to ``m`` the SRAM write ports of ``top`` gated by ``busy`` (docs/spec.md section 6.1: a
    write while busy is dropped and sets the sticky ``wr_ignored``) and the ``busy``, ``done``,
    ``wr_ignored`` outputs. Shared by the inference tops. With ``accept`` (the start taken) given,
    ``wr_ignored`` is cleared by it here, else the caller clears it."""
    for port, sram in ((top.env_wr, env), (top.policy_wr, act)):
        m.d.comb += [
            sram.wr.addr.eq(port.addr),
            sram.wr.data.eq(port.data),
            sram.wr.en.eq(port.en & ~busy),
        ]
    ignored = busy & (top.env_wr.en | top.policy_wr.en)
    if accept is None:
        with m.If(ignored):
            m.d.sync += wr_ignored.eq(1)
    else:
        # one expression, no enable: a LUT level or two on the D input, where an If chain would
        # make busy a flip-flop's clock enable (on an iCE40 through a global buffer)
        m.d.sync += wr_ignored.eq(~accept & (wr_ignored | ignored))
    m.d.comb += [
        top.busy.eq(busy),
        top.done.eq(started & ~busy),
        top.wr_ignored.eq(wr_ignored),
    ]
