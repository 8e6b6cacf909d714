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
:class:`TwoAgentAccelerator` two agents interleaved on that datapath
=====================  =====================================================

The gateware imports only the contract modules of :mod:`qaccel`.
"""

from gateware.blocks.action_sram import ActionSRAM
from gateware.blocks.comparator import EqualityComparator
from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.counters import EpisodeCounter, StepCounter
from gateware.blocks.env_sram import EnvSRAM
from gateware.blocks.epsilon_greedy import EpsilonGreedy
from gateware.blocks.prng import PRNG, xorshift32_expr
from gateware.blocks.slip import Slip
from gateware.tops.two_agent import TwoAgentAccelerator
from gateware.tops.pipelined import PipelinedAccelerator
from gateware.tops.thesis import QAccelerator, record_layout, trace_signature

from .tops import TOPS, top_class

__all__ = ["ActionSRAM", "EqualityComparator", "CoordUnit", "EpisodeCounter", "StepCounter",
           "EnvSRAM", "EpsilonGreedy", "PRNG", "xorshift32_expr", "Slip", "QAccelerator", "PipelinedAccelerator", "TwoAgentAccelerator", "TOPS", "top_class",
           "record_layout", "trace_signature"]
