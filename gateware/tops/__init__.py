"""The inference tops by architecture and number of agents (docs/spec.md sections 4.2, 4.3)."""

from gateware.tops.two_agent import TwoAgentAccelerator, TwoAgentBlocks
from gateware.tops.pipelined import PipelinedAccelerator
from gateware.tops.thesis import Blocks, QAccelerator

__all__ = ["Blocks", "TwoAgentBlocks", "QAccelerator", "PipelinedAccelerator", "TwoAgentAccelerator", "TOPS", "top_class"]

#: The one-agent inference top of each architecture of :data:`qaccel.runconfig.ARCHS`.
TOPS = {"thesis": QAccelerator, "pipelined": PipelinedAccelerator}


def top_class(arch, agents=1):
    """The inference top of ``arch`` with ``agents`` agents (2 only with ``arch="pipelined"``)."""
    return TwoAgentAccelerator if agents == 2 else TOPS[arch]
