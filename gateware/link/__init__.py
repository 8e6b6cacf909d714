"""The board around a core: UART, the framed host link, the clock crossing, the serial I/O wrapper and the board design (docs/uart.md, docs/board.md)."""
