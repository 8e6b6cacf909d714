"""What the host link drives (docs/uart.md): the commands, configuration and memories of a core.

An inference top (:class:`~gateware.tops.thesis.QAccelerator` and its pipelined and
two-agent forms) takes CONFIG and WRITE_POLICY; the on-chip learner
(:class:`~gateware.learn.learner.QLearner`) takes LEARN_CONFIG, WRITE_Q, READ_Q and
READ_POLICY; the pipelined learner (:class:`~gateware.learn.pipelined.PipelinedLearner`) takes
LEARN_CONFIG in its own layout (``lagged`` where the classic one has ``mode`` and ``sarsa``),
WRITE_Q and READ_Q (it has no policy memory: the host forms the policy words from the table).
All take WRITE_ENV, START, CREDIT, STATUS and INFO.
"""

import enum
from dataclasses import dataclass


class Command(enum.IntEnum):
    """Command frame types, host to board (docs/uart.md, "Commands")."""

    INFO = 0x01
    WRITE_ENV = 0x02
    WRITE_POLICY = 0x03
    CONFIG = 0x04
    START = 0x05
    CREDIT = 0x06
    STATUS = 0x07
    WRITE_Q = 0x08
    LEARN_CONFIG = 0x09
    READ_Q = 0x0A
    READ_POLICY = 0x0B


#: The CONFIG payload: (field, bytes), little-endian, in this order (17 bytes).
CONFIG_FIELDS = (("episodes", 4), ("max_steps", 4), ("start_a", 1), ("start_b", 1),
                 ("epsilon", 2), ("seed", 4), ("slippery", 1))
#: The LEARN_CONFIG payload (39 bytes): the inputs of :class:`~gateware.learn.learner.QLearner`.
LEARN_CONFIG_FIELDS = (("mode", 1), ("sarsa", 1), ("episodes", 4), ("max_steps", 4), ("start_a", 1),
                       ("start_b", 1), ("alpha", 2), ("gamma", 2), ("eps0", 2), ("eps_min", 2), ("decay", 2),
                       ("r_step", 4), ("r_obstacle", 4), ("r_goal", 4), ("seed", 4), ("slippery", 1))
#: The pipelined learner's LEARN_CONFIG payload (38 bytes): ``lagged`` (0 exact, 1 lagged by its
#: pipeline's depth, docs/spec.md 9.8), then the classic learner's fields from ``episodes`` on.
PIPELINED_LEARN_CONFIG_FIELDS = (("lagged", 1),) + LEARN_CONFIG_FIELDS[2:]
def pipelined_learn_fields(walls=False, random_starts=False):
    """The pipelined learner's LEARN_CONFIG fields: :data:`PIPELINED_LEARN_CONFIG_FIELDS`, then ``r_wall``
    (4 bytes) in its walls form (42 bytes), then ``random_starts`` (1 byte: 0 or 1) when it is built with
    exploring starts (docs/spec.md 11.2; ``start_a``/``start_b`` are then the fallback cell)."""
    return (PIPELINED_LEARN_CONFIG_FIELDS + ((("r_wall", 4),) if walls else ())
            + ((("random_starts", 1),) if random_starts else ()))


#: INFO's W byte (docs/uart.md): W in bits 0..5; bit 6 set on the pipelined learner's bitstream, bit 7
#: on its walls form (docs/spec.md 11.1: 3-bit tiles, and ``r_wall`` (4 bytes) at the end of LEARN_CONFIG).
PIPELINED_FLAG, WALLS_FLAG = 0x40, 0x80
#: INFO's agents byte (docs/uart.md): the agents in bits 0..5; bit 6 set on a pipelined learner built with
#: random ties (docs/spec.md 11.3), bit 7 on one built with exploring starts (11.2: ``random_starts`` (1 byte)
#: at the end of LEARN_CONFIG).
RANDOM_TIES_FLAG, RANDOM_STARTS_FLAG = 0x40, 0x80
#: Fields that must not be 0 (VALUE).
NONZERO = ("episodes", "max_steps", "seed")


def word_bytes(bits):
    """Bytes one memory word of ``bits`` bits takes in a frame (little-endian)."""
    return (bits + 7) // 8


@dataclass(frozen=True)
class LinkTarget:
    """A core as the host link sees it.

    ``config`` is the configuration command and its ``fields``; ``writes`` and ``reads`` are
    ``(command, port name, word bits)`` of its memory ports (a write port per WRITE command,
    a read port per READ command: combinational, or synchronous with its address held, which the
    crossing's snapshot allows); ``saturated`` says whether it has that output (STATUS flag bit 4);
    ``q_bits`` is W (0 for an inference top), ``pipelined`` marks the pipelined learner and ``walls``
    its walls form: INFO's W byte is ``q_bits`` with ``PIPELINED_FLAG`` and ``WALLS_FLAG`` (:attr:`info_byte`);
    ``random_ties`` and ``random_starts`` its build options, INFO's agents byte's ``RANDOM_TIES_FLAG`` and
    ``RANDOM_STARTS_FLAG`` (:meth:`agents_byte`).
    """

    config: Command
    fields: tuple
    writes: tuple
    reads: tuple
    saturated: bool
    q_bits: int
    pipelined: bool = False
    walls: bool = False
    random_ties: bool = False
    random_starts: bool = False

    @property
    def info_byte(self):
        """INFO's W byte (docs/uart.md)."""
        return self.q_bits | (PIPELINED_FLAG if self.pipelined else 0) | (WALLS_FLAG if self.walls else 0)

    def agents_byte(self, agents):
        """INFO's agents byte (docs/uart.md) for ``agents`` agents."""
        return (agents | (RANDOM_TIES_FLAG if self.random_ties else 0)
                | (RANDOM_STARTS_FLAG if self.random_starts else 0))

    @property
    def config_bytes(self):
        return sum(n for _, n in self.fields)

    @property
    def commands(self):
        """Every command the target answers."""
        return ((Command.INFO, Command.STATUS, Command.START, Command.CREDIT, self.config)
                + tuple(c for c, _, _ in self.writes + self.reads))


def target_of(core):
    """The :class:`LinkTarget` of ``core``: a learner if it has a Q write port (the pipelined one if it has
    a ``lagged`` input; its options from its ``r_wall`` and ``random_starts`` inputs and ``random_ties``),
    else an inference top."""
    if hasattr(core, "q_bits") and hasattr(core, "lagged"):
        row_bits = core.n_actions * core.q_bits
        walls, starts = hasattr(core, "r_wall"), hasattr(core, "random_starts")
        return LinkTarget(Command.LEARN_CONFIG, pipelined_learn_fields(walls, starts),
                          ((Command.WRITE_ENV, "env_wr", core.tile_bits), (Command.WRITE_Q, "q_wr", row_bits)),
                          ((Command.READ_Q, "q_rd", row_bits),), True, core.q_bits, pipelined=True, walls=walls,
                          random_ties=core.random_ties, random_starts=starts)
    if hasattr(core, "q_bits") and hasattr(core, "policy_rd"):
        row_bits = core.n_actions * core.q_bits
        return LinkTarget(Command.LEARN_CONFIG, LEARN_CONFIG_FIELDS,
                          ((Command.WRITE_ENV, "env_wr", 2), (Command.WRITE_Q, "q_wr", row_bits)),
                          ((Command.READ_Q, "q_rd", row_bits), (Command.READ_POLICY, "policy_rd", core.word_bits)),
                          True, core.q_bits)
    return LinkTarget(Command.CONFIG, CONFIG_FIELDS,
                      ((Command.WRITE_ENV, "env_wr", 2), (Command.WRITE_POLICY, "policy_wr", core.word_bits)),
                      (), False, 0)
