# amaranth: UnusedElaboratable=no
"""Bad frames against the complete board design, bit by bit on the UART pins: every garbled,
dropped or truncated frame gets its docs/uart.md error reply within the frame time-out, changes
nothing, and the next good command works; refused commands name their reason."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateware.link.board import BoardDesign
from qaccel.board import Board
from qaccel.board.protocol import (Command, Error, FrameParser, Reply, Status, config_payload, encode,
                                   write_payloads)
from qaccel.board.sim_port import SimSerial
from qaccel.maps import load_map
from qaccel.pack import pack
from qaccel.runconfig import RunConfig
from qaccel.runs.inference import run_model

from conftest import random_q

CLK, DIVISOR, TIMEOUT = 1_000_000, 4, 400
BYTE = 10 * DIVISOR
GRID = load_map("thesis4x4")
Q = random_q(GRID, 4, 11)
IMAGE = pack(GRID, Q)
RUN = RunConfig.make(3, 12, 30000, 5, True)


def fresh(ratio=1.0):
    """A board design whose accelerator clock is ``ratio`` times the link's."""
    design = BoardDesign(4, 4, 4, IMAGE.value_bits, clk_hz=CLK, divisor=DIVISOR, timeout=TIMEOUT,
                         core_hz=round(CLK * ratio))
    return SimSerial(design, timeout=0.02)


def replies(port, until_quiet_cycles=3 * TIMEOUT):
    """Every frame the board sends until it has been quiet for ``until_quiet_cycles``, and the cycle
    at which the last one was complete, counted from the end of the host's last byte."""
    port.flush()
    parser, frames, t0, last = FrameParser(), [], port.cycle, None
    while True:
        saved = port.timeout
        port.timeout = until_quiet_cycles / CLK
        data = port.read(1)
        port.timeout = saved
        if not data:
            assert parser.pending == 0 and parser.bad_crc == 0
            return frames, last
        got = parser.feed(data)
        if got:
            frames += got
            last = port.cycle - t0


def errors_of(frames):
    assert all(f.type == Reply.ERROR and len(f.payload) == 2 for f in frames), frames
    return [Error(f.payload[0]) for f in frames]


def good_run_still_works(port):
    """The board's state is unchanged: a full load and run gives the model's records."""
    board = Board(port, timeout=0.02)
    assert board.run(IMAGE, GRID.start, RUN, window=3).records == run_model(GRID, Q, RUN)


def still_answers(port, configured=False):
    """No hang: the next good command is answered, and nothing was configured by the bad frame."""
    port.write(encode(Command.STATUS))
    (f,), _ = replies(port)
    assert f.type == Reply.OK | Command.STATUS and Status.parse(f.payload).configured == configured


WRITE = encode(Command.WRITE_POLICY, write_payloads(IMAGE.policy, IMAGE.word_bits)[0])
CONFIG = encode(Command.CONFIG, config_payload(RUN, GRID.start))


def garble(frame, i, bit):
    f = bytearray(frame)
    f[i] ^= 1 << bit
    return bytes(f)


@pytest.mark.parametrize("what", ["sync", "type", "length", "payload", "crc"])
def test_garbled_byte(what):
    frame = CONFIG
    i = {"sync": 0, "type": 1, "length": 2, "payload": 5, "crc": len(frame) - 1}[what]
    port = fresh()
    port.write(garble(frame, i, 2))
    frames, last = replies(port)
    want = {"sync": Error.JUNK, "type": Error.CRC, "payload": Error.CRC, "crc": Error.CRC,
            # a length 4 higher: the frame stops short of it (TIMEOUT); 4 lower: the CRC is read early
            "length": Error.TIMEOUT if frame[2] & 4 == 0 else Error.CRC}[what]
    assert errors_of(frames)[:1] == [want]
    # the reply is there within the frame's bytes plus one frame time-out (and its own 7 bytes)
    assert last <= 8 * BYTE + TIMEOUT + 50
    still_answers(port)


@pytest.mark.parametrize("i", [1, 2, 4, 9, -2, -1])
def test_dropped_byte_times_out(i):
    port = fresh()
    frame = bytearray(CONFIG)
    del frame[i]
    port.write(bytes(frame))
    frames, last = replies(port)
    errors = errors_of(frames)
    if i in (1, 2):    # the type or length byte lost: the next bytes are read as them, and the rest as junk
        assert errors[0] in (Error.CRC, Error.TIMEOUT) and set(errors[1:]) <= {Error.JUNK}
    else:              # the frame is one byte short of its length
        assert errors == [Error.TIMEOUT]
    assert last <= 8 * len(frames) * BYTE + TIMEOUT + 50
    still_answers(port)


@pytest.mark.parametrize("keep", [1, 2, 3, 10, len(WRITE) - 1])
def test_truncated_frame_times_out(keep):
    port = fresh()
    port.write(WRITE[:keep])
    frames, _ = replies(port)
    assert errors_of(frames) == [Error.TIMEOUT]
    still_answers(port)


def test_junk_between_frames_is_reported_once_the_line_is_quiet():
    port = fresh()
    port.write(bytes([0x00, 0x13, 0xFF, 0x5A]))
    frames, _ = replies(port)
    assert errors_of(frames) == [Error.JUNK]
    port.write(encode(Command.STATUS))
    (f,), _ = replies(port)
    assert f.type == Reply.OK | Command.STATUS and not Status.parse(f.payload).configured


#: A WRITE of an all-zero policy (every action 0, left: the agent bumps into the wall at the start).
ZERO_WRITE = encode(Command.WRITE_POLICY, write_payloads([0] * 16, IMAGE.word_bits)[0])


def test_the_zero_write_would_show():
    """The records of the zero policy differ from Q's: a damaged ZERO_WRITE that wrote would be seen."""
    assert run_model(GRID, Q, RUN) != run_model(GRID, np.eye(4)[[0] * 16], RUN)


@settings(max_examples=5, deadline=None)
@given(st.data())
def test_random_damage_always_gets_an_error_reply(data):
    """Any bit flips, drops or a cut in a command frame: error replies only (never an OK, never
    silence), all within a time-out of the last byte; the damaged frame wrote nothing (the
    loaded policy still runs as the model says); then a good run works."""
    frame = bytearray(data.draw(st.sampled_from([ZERO_WRITE, CONFIG, encode(Command.START, b"\x01\x00")])))
    for _ in range(data.draw(st.integers(1, 3))):
        kind = data.draw(st.sampled_from(["flip", "drop", "cut"]))
        i = data.draw(st.integers(0, len(frame) - 1))
        if kind == "flip":
            frame[i] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "drop":
            del frame[i]
        else:
            del frame[max(1, i):]
        if not frame:
            frame = bytearray(b"\x00")
    port = fresh()
    board = Board(port, timeout=0.02)
    board.load(IMAGE)
    port.write(bytes(frame))
    frames, last = replies(port)
    assert frames and errors_of(frames)
    assert last <= 8 * len(frames) * BYTE + TIMEOUT + 100
    assert board.run(IMAGE, GRID.start, RUN, window=3, load=False).records == run_model(GRID, Q, RUN)


def command(port, cmd, payload=b""):
    port.write(encode(cmd, payload))
    (f,), _ = replies(port)
    return f


def test_refused_commands_name_their_reason_and_change_nothing():
    port = fresh()
    assert errors_of([command(port, Command.START, b"\x01\x00")]) == [Error.STATE]
    assert errors_of([command(port, 0x33)]) == [Error.UNKNOWN]
    assert errors_of([command(port, Command.CONFIG, config_payload(RUN, GRID.start)[:-1])]) == [Error.LENGTH]
    assert errors_of([command(port, Command.INFO, b"\x00")]) == [Error.LENGTH]
    assert errors_of([command(port, Command.WRITE_POLICY, b"\x00\x00\x01")]) == [Error.LENGTH]  # half a word
    bad_runs = [RunConfig(0, 5), RunConfig(5, 0), RunConfig(256, 5), RunConfig(5, 256), RunConfig(5, 5, seed=0)]
    for bad in bad_runs:
        assert errors_of([command(port, Command.CONFIG, config_payload(bad, (0, 0)))]) == [Error.VALUE], bad
    for start in ((4, 0), (0, 4)):
        assert errors_of([command(port, Command.CONFIG, config_payload(RUN, start))]) == [Error.VALUE]
    slip = bytearray(config_payload(RUN, GRID.start))
    slip[-1] = 2
    assert errors_of([command(port, Command.CONFIG, bytes(slip))]) == [Error.VALUE]
    # a word past the end of the memory, or wider than the word
    assert errors_of([command(port, Command.WRITE_ENV, (15).to_bytes(2, "little") + b"\x01\x01")]) == [Error.VALUE]
    assert errors_of([command(port, Command.WRITE_ENV, b"\x00\x00" + b"\x04")]) == [Error.VALUE]
    f = command(port, Command.STATUS)
    assert not Status.parse(f.payload).configured
    good_run_still_works(port)


@pytest.mark.parametrize("ratio", [1.0, 0.45, 4.3])
def test_busy_refuses_writes_config_and_start_but_grants_credits(ratio):
    """BUSY from the START's own exchange on (the accelerator's clock slower, equal, faster)."""
    port = fresh(ratio)
    board = Board(port, timeout=0.02)
    board.load(IMAGE)
    board.configure(RUN, GRID.start)
    board.start(0)                                       # runs, and waits for credits
    for cmd, payload in ((Command.WRITE_ENV, b"\x00\x00\x01"), (Command.CONFIG, CONFIG[3:-2]),
                         (Command.START, b"\x01\x00")):
        assert errors_of([command(port, cmd, payload)]) == [Error.BUSY]
    assert not board.status().wr_ignored                 # refused before reaching the accelerator
    board.credit(0xFFFF)
    while len(board._records) < RUN.episodes:
        board._records.extend(f.payload for f in board._frames() if f.type == Reply.RECORD)
    status = board.status()
    assert status.done and status.credits == 0xFFFF - RUN.episodes
    n = RUN.episodes + 1                                 # one more would make 65536 credits
    assert errors_of([command(port, Command.CREDIT, n.to_bytes(2, "little"))]) == [Error.VALUE]
    assert command(port, Command.CREDIT, (n - 1).to_bytes(2, "little")).type == Reply.OK | Command.CREDIT
    assert board.status().credits == 0xFFFF
