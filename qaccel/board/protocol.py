"""The host side of the UART protocol (docs/uart.md): frames, payloads, replies, and the link's figures.

The command, reply and error codes are the gateware's own
(:mod:`gateware.link.host_link`, :mod:`gateware.link.frames`); the CRC is computed with
``amaranth.lib.crc``'s software model of the same algorithm.
"""

from dataclasses import dataclass

from gateware.link.frames import CRC, MAX_PAYLOAD, SYNC, Error
from gateware.link.host_link import CONFIG_FIELDS, PROTOCOL_VERSION, STATUS_BYTES, Command, Reply, word_bytes
from gateware.link.target import (LEARN_CONFIG_FIELDS, PIPELINED_FLAG, RANDOM_STARTS_FLAG, RANDOM_TIES_FLAG,
                                  WALLS_FLAG, pipelined_learn_fields)

__all__ = ["SYNC", "CRC", "MAX_PAYLOAD", "Error", "Command", "Reply", "PROTOCOL_VERSION", "crc16", "encode",
           "FrameParser", "Info", "Status", "config_payload", "write_payloads", "LinkFigures",
           "FRAME_OVERHEAD", "UART_BITS_PER_BYTE", "learn_config_payload", "q_row_word", "q_row_values"]

#: Bytes a frame adds to its payload: SYNC, type, length, two CRC bytes.
FRAME_OVERHEAD = 5
#: 8N1: a start bit, 8 data bits, a stop bit.
UART_BITS_PER_BYTE = 10
_CRC = CRC(data_width=8)


def crc16(data):
    """CRC-16/CCITT-FALSE of ``data`` (bytes)."""
    return _CRC.compute(bytes(data))


def encode(frame_type, payload=b""):
    """The bytes of one frame (docs/uart.md, "Frames")."""
    payload = bytes(payload)
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes: at most {MAX_PAYLOAD}")
    body = bytes([frame_type, len(payload)]) + payload
    return bytes([SYNC]) + body + crc16(body).to_bytes(2, "big")


@dataclass(frozen=True)
class Frame:
    type: int
    payload: bytes


class FrameParser:
    """Turns the bytes the board sends into :class:`Frame` objects.

    :meth:`feed` takes bytes and returns the frames they complete. Bytes
    before a SYNC are skipped and counted in ``skipped``; a frame whose CRC is
    wrong is counted in ``bad_crc`` and dropped (its bytes after the SYNC are
    searched again for a SYNC).
    """

    def __init__(self):
        self.buf = bytearray()
        self.skipped = 0
        self.bad_crc = 0

    def feed(self, data):
        self.buf += data
        out = []
        while True:
            i = self.buf.find(SYNC)
            if i < 0:
                self.skipped += len(self.buf)
                self.buf.clear()
                return out
            self.skipped += i
            del self.buf[:i]
            if len(self.buf) < 3 or len(self.buf) < self.buf[2] + FRAME_OVERHEAD:
                return out
            n = self.buf[2] + FRAME_OVERHEAD
            frame = bytes(self.buf[:n])
            if crc16(frame[1:-2]) == int.from_bytes(frame[-2:], "big"):
                out.append(Frame(frame[1], frame[3:-2]))
                del self.buf[:n]
            else:
                self.bad_crc += 1
                del self.buf[:1]

    @property
    def pending(self):
        """Bytes of an incomplete frame held back."""
        return len(self.buf)


@dataclass(frozen=True)
class Info:
    """The INFO reply: what the bitstream was built for."""

    version: int
    rows: int
    cols: int
    n_actions: int
    word_bits: int
    episode_bits: int
    step_bits: int
    record_bytes: int
    clk_hz: int
    divisor: int
    timeout_cycles: int
    agents: int = 1
    q_bits: int = 0               # W of a learner bitstream; 0: an inference top
    core_hz: int = 0              # the accelerator's clock (``clk_hz`` is the link's)
    pipelined: bool = False       # the pipelined learner's bitstream (INFO's W byte, bit 6)
    walls: bool = False           # ... its walls form (bit 7): 3-bit tiles, r_wall in LEARN_CONFIG
    random_ties: bool = False     # ... built with random ties (the agents byte, bit 6)
    random_starts: bool = False   # ... with exploring starts (bit 7): random_starts last in LEARN_CONFIG

    #: Bytes of the INFO payload.
    SIZE = 26

    @classmethod
    def parse(cls, payload):
        if len(payload) != cls.SIZE or payload[0] != PROTOCOL_VERSION:
            raise ValueError(f"INFO reply of {len(payload)} bytes, version {payload[:1].hex() or '-'}: expected "
                             f"{cls.SIZE} bytes of version {PROTOCOL_VERSION} (rebuild the bitstream)")
        words = [int.from_bytes(payload[i:i + 4], "little") for i in (8, 12, 16)]
        agents, w = payload[20], payload[21]
        return cls(*payload[:8], *words, agents & ~(RANDOM_TIES_FLAG | RANDOM_STARTS_FLAG),
                   w & ~(PIPELINED_FLAG | WALLS_FLAG), int.from_bytes(payload[22:26], "little"),
                   bool(w & PIPELINED_FLAG), bool(w & WALLS_FLAG), bool(agents & RANDOM_TIES_FLAG),
                   bool(agents & RANDOM_STARTS_FLAG))

    @property
    def learner(self):
        """The bitstream is the on-chip learner (docs/uart.md, "The learner bitstream")."""
        return self.q_bits > 0

    @property
    def agent_bits(self):
        """Bits of the record's ``agent`` field (docs/spec.md section 4.3)."""
        return 1 if self.agents == 2 else 0

    @property
    def baud(self):
        return self.clk_hz / self.divisor

    @property
    def timeout_s(self):
        return self.timeout_cycles / self.clk_hz


@dataclass(frozen=True)
class Status:
    """The STATUS reply."""

    busy: bool
    done: bool
    wr_ignored: bool
    configured: bool
    saturated: bool
    credits: int
    records: int
    cycles: int

    @classmethod
    def parse(cls, payload):
        if len(payload) != STATUS_BYTES:
            raise ValueError(f"STATUS reply of {len(payload)} bytes, expected {STATUS_BYTES}")
        f = payload[0]
        return cls(bool(f & 1), bool(f & 2), bool(f & 4), bool(f & 8), bool(f & 16),
                   int.from_bytes(payload[1:3], "little"),
                   int.from_bytes(payload[3:7], "little"), int.from_bytes(payload[7:11], "little"))


def config_payload(run, start):
    """The CONFIG payload of ``run`` (a :class:`qaccel.runconfig.RunConfig`) from ``start`` = (a, b)."""
    values = {"episodes": run.episodes, "max_steps": run.max_steps, "start_a": start[0], "start_b": start[1],
              "epsilon": run.epsilon, "seed": run.seed, "slippery": int(run.slippery)}
    return b"".join(int(values[name]).to_bytes(n, "little") for name, n in CONFIG_FIELDS)


def words_per_frame(bits):
    """Memory words one WRITE frame carries: as many as fit 255 payload bytes after the address."""
    return (MAX_PAYLOAD - 2) // word_bytes(bits)


def write_payloads(words, bits):
    """The WRITE_ENV / WRITE_POLICY payloads that load ``words`` (address order from 0), one per frame."""
    per, wb = words_per_frame(bits), word_bytes(bits)
    out = []
    for addr in range(0, len(words), per):
        chunk = words[addr:addr + per]
        out.append(addr.to_bytes(2, "little") + b"".join(int(w).to_bytes(wb, "little") for w in chunk))
    return out


@dataclass(frozen=True)
class LinkFigures:
    """What the link carries at ``baud``, from the protocol's byte counts (8N1: 10 bits a byte).

    A WRITE frame is answered before the next one is sent, so loading a memory
    costs its frames, their replies (5 bytes each) and, on a real port, one
    round trip of the host's USB stack per frame (not counted here).
    """

    baud: float
    record_bytes: int

    @property
    def record_frame_bytes(self):
        return self.record_bytes + FRAME_OVERHEAD

    @property
    def records_per_second(self):
        return self.baud / (UART_BITS_PER_BYTE * self.record_frame_bytes)

    def load_bytes(self, depth, bits):
        """(host-to-board bytes, board-to-host bytes) of loading ``depth`` words of ``bits`` bits."""
        frames = write_payloads([0] * depth, bits)
        return sum(len(p) + FRAME_OVERHEAD for p in frames), FRAME_OVERHEAD * len(frames)

    def load_seconds(self, depth, bits):
        """Wire time of loading ``depth`` words of ``bits`` bits, requests and replies in turn."""
        out, back = self.load_bytes(depth, bits)
        return (out + back) * UART_BITS_PER_BYTE / self.baud


def learn_config_payload(cfg, start, mode=0, pipelined=False, walls=False, random_starts=False):
    """The LEARN_CONFIG payload of ``cfg`` (a :class:`qaccel.learnconfig.LearnConfig`) from ``start``
    (docs/uart.md, "The learner bitstream"): the rewards as W-bit two's complement. ``pipelined``: the
    pipelined learner's layout, ``lagged`` = 1 when ``cfg.lag`` is not 0 (the host checks the lag first);
    ``walls``: its walls form's, R_W (``r_wall``) after the classic fields; ``random_starts``: a bitstream
    built with exploring starts, the field ``random_starts`` last (1 with ``cfg.starts`` "random", when
    ``start`` is the fallback cell, :func:`qaccel.backends.amaranth.learner.start_cell`)."""
    mask = (1 << cfg.q_bits) - 1
    values = {"mode": mode, "sarsa": int(cfg.algo == "sarsa"), "lagged": int(cfg.lag != 0), "episodes": cfg.episodes,
              "max_steps": cfg.max_steps, "start_a": start[0], "start_b": start[1], "alpha": cfg.alpha_q,
              "gamma": cfg.gamma_q, "eps0": cfg.eps0, "eps_min": cfg.eps_min, "decay": cfg.decay_q,
              "r_step": cfg.r_step & mask, "r_obstacle": cfg.r_obstacle & mask, "r_goal": cfg.r_goal & mask,
              "seed": cfg.seed, "slippery": int(cfg.slippery), "r_wall": cfg.r_wall & mask,
              "random_starts": int(cfg.starts == "random")}
    fields = pipelined_learn_fields(walls, random_starts) if pipelined else LEARN_CONFIG_FIELDS
    return b"".join(int(values[name]).to_bytes(n, "little") for name, n in fields)


def q_row_word(row, q_bits):
    """A Q-table row (signed integers, entry 0 first) as the integer WRITE_Q sends: W-bit two's
    complement entries, entry 0 in the least significant bits."""
    mask = (1 << q_bits) - 1
    return sum((int(v) & mask) << (q_bits * i) for i, v in enumerate(row))


def q_row_values(word, n_actions, q_bits):
    """The inverse of :func:`q_row_word`: the signed entries of a READ_Q word."""
    mask, sign = (1 << q_bits) - 1, 1 << (q_bits - 1)
    return [(((word >> (q_bits * i)) & mask) ^ sign) - sign for i in range(n_actions)]
