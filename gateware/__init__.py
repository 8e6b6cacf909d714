"""The qaccel gateware: one Amaranth component per thesis block (the thesis, section 3.5.1) and the top.

=====================  =====================================================
block                  thesis
=====================  =====================================================
:class:`EnvSRAM`       SRAM1, the environment (2-bit tile codes)
:class:`ActionSRAM`    SRAM2, the policy ("action:reward" words)
:class:`StepCounter`   step counter
:class:`EpisodeCounter` episode counter
:class:`EqualityComparator` comparators (obstacle, goal, step limit, bounds)
:class:`CoordUnit`     ADD/SUB/BUF coordinate unit
:class:`PRNG`          xorshift32 (future work: dynamic policy)
:class:`EpsilonGreedy` the dynamic policy block (epsilon-greedy)
:class:`Slip`          slippery (stochastic) environment
:class:`QAccelerator`  the top (Fig 3.13)
:class:`PipelinedAccelerator` the same top with block-RAM reads, two stages
:class:`InterleavedAccelerator` two agents interleaved on that datapath
=====================  =====================================================

The gateware imports only the contract modules of :mod:`qaccel`.
"""

from .action_sram import ActionSRAM
from .comparator import EqualityComparator
from .coord_unit import CoordUnit
from .counters import EpisodeCounter, StepCounter
from .env_sram import EnvSRAM
from .policy import EpsilonGreedy
from .prng import PRNG, xorshift32_expr
from .slip import Slip
from .interleaved_top import InterleavedAccelerator
from .pipelined_top import PipelinedAccelerator
from .top import QAccelerator, record_layout, trace_signature

from .tops import TOPS, top_class

__all__ = ["ActionSRAM", "EqualityComparator", "CoordUnit", "EpisodeCounter", "StepCounter",
           "EnvSRAM", "EpsilonGreedy", "PRNG", "xorshift32_expr", "Slip", "QAccelerator", "PipelinedAccelerator", "InterleavedAccelerator", "TOPS", "top_class",
           "record_layout", "trace_signature"]
