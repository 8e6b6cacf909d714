"""qaccel on a real board: bitstreams (:mod:`.build`), the UART protocol (:mod:`.protocol`, docs/uart.md),
the host driver (:class:`Board`: ``run`` on an inference bitstream, ``learn`` on the learner's) and a
simulated serial port for tests (:mod:`.sim_port`)."""

from .driver import Board, BoardLearn, BoardRun, LinkError

__all__ = ["Board", "BoardLearn", "BoardRun", "LinkError"]
