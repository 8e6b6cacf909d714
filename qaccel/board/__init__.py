"""qaccel on a real board: bitstreams (:mod:`.build`), the UART protocol (:mod:`.protocol`, docs/uart.md),
the host driver (:class:`Board`) and a simulated serial port for tests (:mod:`.sim_port`)."""

from .driver import Board, BoardRun, LinkError

__all__ = ["Board", "BoardRun", "LinkError"]
