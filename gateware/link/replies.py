"""The host link's replies (docs/uart.md): the protocol version, the frame types the board sends,
the INFO and STATUS payloads, and which reply the engine has pending."""

import enum

from gateware.link.target import CONFIG_FIELDS, target_of

__all__ = ["PROTOCOL_VERSION", "Reply", "CONFIG_BYTES", "STATUS_BYTES", "info_payload", "record_bytes"]

#: docs/uart.md version this engine implements (the first byte of the INFO reply); 2 added the
#: agents and W bytes at the end of INFO and the learner's commands, 3 the accelerator's clock
#: (its own domain since 3).
PROTOCOL_VERSION = 3


class Reply(enum.IntEnum):
    """Frame types board to host besides OK replies, which are ``OK | command``."""

    OK = 0x80
    ERROR = 0xC0
    RECORD = 0xC1


CONFIG_BYTES = sum(n for _, n in CONFIG_FIELDS)
#: Bytes of the STATUS reply: flags, credits (2), records sent (4), cycles (4).
STATUS_BYTES = 11


def info_payload(accel, clk_hz, divisor, timeout, core_hz=None):
    """The INFO reply's bytes: version, rows, cols, actions, policy word bits, episode bits,
    step bits, record bytes, then the link's clock in Hz, the UART divisor and the frame time-out
    in link cycles (each 4 bytes, little-endian), then the number of agents and W (1 byte each;
    W 0 for an inference top, bit 6 set on the pipelined learner, bit 7 on its walls form; the agents
    byte's bits 6 and 7 the pipelined learner's random ties and exploring starts), then the accelerator's
    clock in Hz (4 bytes; ``clk_hz`` if None)."""
    head = [PROTOCOL_VERSION, accel.rows, accel.cols, accel.n_actions, accel.word_bits,
            accel.episode_bits, accel.step_bits, record_bytes(accel)]
    target = target_of(accel)
    return (bytes(head) + b"".join(int(v).to_bytes(4, "little") for v in (clk_hz, divisor, timeout))
            + bytes([target.agents_byte(getattr(accel, "agents", 1)), target.info_byte])
            + int(clk_hz if core_hz is None else core_hz).to_bytes(4, "little"))


def record_bytes(accel):
    """Bytes of a RECORD payload: the record struct (docs/spec.md section 5.1), little-endian."""
    return (accel.record_layout.size + 7) // 8


class _Reply(enum.IntEnum):
    EMPTY = 0
    INFO = 1
    STATUS = 2
    ERROR = 3
