"""The host driver: :class:`Board` talks the UART protocol (docs/uart.md) over a pyserial port.

    from qaccel.board import Board
    with Board.open("/dev/ttyUSB1", 115200) as board:
        result = board.run(image, start, run)      # records equal sw.model's

Any object with pyserial's ``write``, ``read``, ``timeout`` and ``in_waiting``
will do as the port: :class:`qaccel.board.sim_port.SimSerial` is the board
design in the Amaranth simulator.
"""

import time
from dataclasses import dataclass

import numpy as np
import serial

from gateware.learn.pipelined import DEFAULT_STAGES

from ..backends.amaranth.learner import start_cell
from ..backends.learners import BOARD, BOARD_BUILD, BOARD_WALLS, check_learner
from ..errors import UserError
from ..learnconfig import policy_words
from ..memmap import MemMap
from ..pack import env_words
from ..record import by_agent, decode
from ..tiles import TILE_BITS, WALL_TILE_BITS
from .protocol import (Command, Error, FrameParser, Info, Reply, Status, config_payload, encode,
                       learn_config_payload, q_row_values, q_row_word, write_payloads)

#: Error codes of a frame damaged on the way: the board executed nothing, so the driver sends it again.
RETRYABLE = (Error.CRC, Error.TIMEOUT, Error.JUNK, Error.LINE)
#: Default record window: credits outstanding at most (docs/uart.md, "Records and credits").
WINDOW = 64


class LinkError(UserError):
    """The board did not answer, answered with an error, or sent a damaged frame."""


class BoardMismatch(UserError):
    """The bitstream on the board was built for another size than the one asked for (exit 2)."""


@dataclass
class BoardRun:
    """What :meth:`Board.run` returns: the records, the board's cycle count and its final status."""

    records: list
    cycles: int
    status: Status


@dataclass
class BoardLearn:
    """What :meth:`Board.learn` returns: the records, the final Q-table (state order, int64), the
    policy words (state order), the saturation flag, the board's cycle count and its final status
    (the fields :func:`qaccel.runs.learning.first_learn_difference` compares, as a ``LearnResult``)."""

    records: list
    q: np.ndarray
    policy: list
    saturated: bool
    cycles: int
    status: Status


class Board:
    """A qaccel bitstream on a board, reached through ``port``.

    Parameters
    ----------
    port : pyserial-like
        Open port (its ``timeout`` is set here).
    timeout : float
        Seconds (simulated seconds for a :class:`~qaccel.board.sim_port.SimSerial`)
        to wait for any byte of an expected reply before giving up.
    retries : int
        How often a command answered by a transmission error (CRC, TIMEOUT,
        JUNK, LINE) is sent again.
    name : str
        How messages name the port (the ``--port`` flag's value).
    """

    def __init__(self, port, timeout=1.0, retries=3, name="the port"):
        self.port = port
        self.port.timeout = timeout
        self.timeout = timeout
        self.retries = retries
        self.name = name
        self.parser = FrameParser()
        self._info = None
        self._records = []          # record payloads received, in order
        self._pending = []          # replies received, not yet returned
        self.retried = 0            # commands sent again after a transmission error
        self.commands = 0           # command frames sent

    @classmethod
    def open(cls, device, baud, timeout=1.0, retries=3):
        """Open ``device`` at ``baud`` with pyserial (8N1, no flow control)."""
        try:
            port = serial.Serial(device, baud, timeout=timeout)
        except (serial.SerialException, OSError, ValueError) as err:
            raise UserError(f"--port {device}: cannot open the serial port ({err})") from None
        return cls(port, timeout, retries, name=device)

    def close(self):
        self.port.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- frames ------------------------------------------------------------------------------
    def _frames(self):
        """Read until at least one frame is complete; return the frames."""
        while True:
            data = self.port.read(max(1, min(self.port.in_waiting, 4096)))
            if not data:
                raise LinkError(f"{self.name}: no reply from the board within {self.timeout} s (is it "
                                "programmed with a qaccel bitstream, and is the baud rate its own?)")
            frames = self.parser.feed(data)
            if self.parser.bad_crc:
                raise LinkError(f"{self.name}: a frame from the board had a wrong CRC (noise on the line); "
                                "records may be lost, run again")
            if frames:
                return frames

    def _reply(self):
        """The next reply frame; records that come first are kept."""
        while True:
            for f in self._frames():
                if f.type == Reply.RECORD:
                    self._records.append(f.payload)
                else:
                    self._pending.append(f)
            if self._pending:
                return self._pending.pop(0)

    def command(self, cmd, payload=b""):
        """Send one command and return its OK reply's payload; raise :class:`LinkError` on an
        ERROR reply (after ``retries`` repeats for a transmission error)."""
        frame = encode(cmd, payload)
        for attempt in range(self.retries + 1):
            self.port.write(frame)
            self.commands += 1
            reply = self._reply()
            if reply.type == Reply.OK | cmd:
                return reply.payload
            if reply.type != Reply.ERROR or len(reply.payload) != 2:
                raise LinkError(f"{self.name}: unexpected frame type 0x{reply.type:02x} in reply to "
                                f"{Command(cmd).name}")
            code = Error(reply.payload[0])
            if code not in RETRYABLE or attempt == self.retries:
                raise LinkError(f"{self.name}: the board refused {Command(cmd).name}: {code.name} "
                                f"({ERROR_TEXT[code]})")
            self.retried += 1
            self._settle()
        raise AssertionError("unreachable")

    def _settle(self):
        """After a damaged frame, wait for the board's frame time-out, so that it has
        dropped the damaged frame's rest and reported it, and read those error replies."""
        info = self._info
        wait = info.timeout_s * 2 if info else 0.0
        if hasattr(self.port, "run_for"):
            self.port.run_for(wait)
        else:
            time.sleep(wait)
        while self.port.in_waiting:
            for f in self.parser.feed(self.port.read(self.port.in_waiting)):
                if f.type == Reply.RECORD:
                    self._records.append(f.payload)
        self._pending = []

    # --- commands ----------------------------------------------------------------------------
    def info(self):
        """The bitstream's sizes, clock, UART divisor and frame time-out (:class:`Info`)."""
        self._info = Info.parse(self.command(Command.INFO))
        return self._info

    def status(self):
        return Status.parse(self.command(Command.STATUS))

    def write_memory(self, cmd, words, bits):
        for payload in write_payloads(words, bits):
            self.command(cmd, payload)

    def load(self, image):
        """Write the environment and policy memories of ``image`` (a :class:`qaccel.pack.Image`)."""
        info = self._info or self.info()
        self.write_memory(Command.WRITE_ENV, image.env, 2)
        self.write_memory(Command.WRITE_POLICY, image.policy, info.word_bits)

    def configure(self, run, start):
        self.command(Command.CONFIG, config_payload(run, start))

    def start(self, credits):
        self._records = []
        self.command(Command.START, int(credits).to_bytes(2, "little"))

    def credit(self, n):
        self.command(Command.CREDIT, int(n).to_bytes(2, "little"))

    def check_fits(self, image, run, start):
        """Raise :class:`BoardMismatch` unless the bitstream fits ``image`` and ``run``."""
        info = self._info or self.info()
        want = (image.memmap.rows, image.memmap.cols, image.n_actions, image.word_bits)
        have = (info.rows, info.cols, info.n_actions, info.word_bits)
        if want != have:
            raise BoardMismatch(f"--map: the bitstream on {self.name} is for a {info.rows}x{info.cols} grid, "
                                f"{info.n_actions} actions, {info.word_bits}-bit policy words; this map and "
                                f"table need {want[0]}x{want[1]}, {want[2]} actions, {want[3]}-bit words: build "
                                "one with qaccel board build")
        for flag, n, bits in (("--episodes", run.episodes, info.episode_bits),
                              ("--max-steps", run.max_steps, info.step_bits)):
            if n >= 1 << bits:
                raise BoardMismatch(f"{flag} {n}: the bitstream's counter is {bits} bits wide (at most "
                                    f"{(1 << bits) - 1})")
        if not (0 <= start[0] < info.rows and 0 <= start[1] < info.cols):
            raise BoardMismatch(f"--start {start[0]},{start[1]}: outside the {info.rows}x{info.cols} grid")

    def run(self, image, start, run, window=WINDOW, load=True):
        """Load ``image`` (unless ``load`` is False), run ``run`` from ``start`` and collect every
        record: a :class:`BoardRun`, the records of a two-agent bitstream agent 0's first
        (:func:`qaccel.record.by_agent`, as the model gives them). At most ``window`` credits
        are outstanding."""
        if not 2 <= window <= 0xFFFF:
            raise ValueError(f"window {window}: expected 2..65535")
        self.check_fits(image, run, start)
        if load:
            self.load(image)
        self.configure(run, start)
        info = self._info
        records, status = self.collect(run.episodes * info.agents, window)   # every agent runs them (spec 4.3)
        return BoardRun(by_agent(records), status.cycles, status)

    def collect(self, total, window=WINDOW):
        """START with credits and collect ``total`` records, granting more as they come (at most
        ``window`` outstanding); ``(records, status)`` once the board says done."""
        info = self._info
        granted = min(total, window)
        self.start(granted)
        while len(self._records) < total:
            outstanding = granted - len(self._records)
            if granted < total and outstanding <= window // 2:
                n = min(window - outstanding, total - granted)
                self.credit(n)           # records that come meanwhile are kept
                granted += n
                continue
            for f in self._frames():
                if f.type == Reply.RECORD:
                    self._records.append(f.payload)
                else:
                    raise LinkError(f"{self.name}: unexpected frame type 0x{f.type:02x} during the run")
        status = self.status()
        records = [decode(int.from_bytes(p, "little"), info.episode_bits, info.step_bits, info.agent_bits)
                   for p in self._records[:total]]
        if len(self._records) != total or status.records != total or not status.done:
            raise LinkError(f"{self.name}: {len(self._records)} records for {total} episodes (all agents); the "
                            f"board says {status.records} sent, done = {status.done}")
        return records, status

    # --- the learner bitstream (docs/uart.md, "The learner bitstream") --------------------------
    def learn(self, grid, cfg, q_init=None, window=WINDOW):
        """Learn on a learner bitstream: load ``grid``'s environment and the table ``q_init``
        (W-bit integers in state order, default 0), run ``cfg`` (a
        :class:`qaccel.learnconfig.LearnConfig`) from the grid's start, collect the records and
        read back the Q-table and the policy memory: a :class:`BoardLearn`."""
        info = self._info or self.info()
        if not info.learner:
            raise BoardMismatch(f"{self.name}: the bitstream is an inference top, not the learner: build one "
                                "with qaccel board build --learn")
        want = (grid.rows, grid.cols, cfg.n_actions, cfg.q_bits)
        have = (info.rows, info.cols, info.n_actions, info.q_bits)
        if want != have:
            raise BoardMismatch(f"--map: the learner on {self.name} is for a {info.rows}x{info.cols} grid, "
                                f"{info.n_actions} actions, W = {info.q_bits}; this run needs {want[0]}x{want[1]}, "
                                f"{want[2]} actions, W = {want[3]}")
        for flag, n, bits in (("--episodes", cfg.episodes, info.episode_bits),
                              ("--max-steps", cfg.max_steps, info.step_bits)):
            if n >= 1 << bits:
                raise BoardMismatch(f"{flag} {n}: the bitstream's counter is {bits} bits wide")
        check_board_learner(info, grid, cfg)
        mm = MemMap(grid.rows, grid.cols)
        table = np.zeros((grid.n_states, cfg.n_actions), dtype=np.int64) if q_init is None else np.asarray(q_init)
        rows = [0] * mm.depth
        for s in range(grid.n_states):
            rows[mm.address(*divmod(s, grid.cols))] = q_row_word(table[s], cfg.q_bits)
        self.write_memory(Command.WRITE_ENV, env_words(grid), WALL_TILE_BITS if info.walls else TILE_BITS)
        self.write_memory(Command.WRITE_Q, rows, cfg.n_actions * cfg.q_bits)
        self.command(Command.LEARN_CONFIG, learn_config_payload(cfg, start_cell(grid, cfg), pipelined=info.pipelined,
                                                                walls=info.walls, random_starts=info.random_starts))
        records, status = self.collect(cfg.episodes, window)
        q = np.zeros((grid.n_states, cfg.n_actions), dtype=np.int64)
        policy = [0] * grid.n_states
        for s in range(grid.n_states):
            addr = mm.address(*divmod(s, grid.cols)).to_bytes(2, "little")
            q[s] = q_row_values(int.from_bytes(self.command(Command.READ_Q, addr), "little"), cfg.n_actions,
                                cfg.q_bits)
            if not info.pipelined:
                policy[s] = int.from_bytes(self.command(Command.READ_POLICY, addr), "little")
        if info.pipelined:              # no policy memory: the words of section 9.3 from the table read back
            policy = policy_words(q, cfg.q_bits)
        return BoardLearn(records, q, policy, status.saturated, status.cycles, status)


#: One phrase per error code, for messages.
ERROR_TEXT = {
    Error.CRC: "the frame's CRC was wrong",
    Error.TIMEOUT: "the frame stopped before its end",
    Error.JUNK: "bytes outside a frame",
    Error.LINE: "a character was lost on the line",
    Error.UNKNOWN: "unknown command",
    Error.LENGTH: "wrong payload length",
    Error.BUSY: "the accelerator is running",
    Error.VALUE: "a field out of range",
    Error.STATE: "START before CONFIG (LEARN_CONFIG on the learner)",
}


#: The lags of the pipelined learner's bitstream (docs/board.md): exact, and its 3-stage pipeline's depth.
BOARD_LAGS = (0, DEFAULT_STAGES)


def check_board_learner(info, grid, cfg):
    """A :class:`~qaccel.errors.UserError` (exit 2) naming the option when the learner bitstream ``info``
    describes cannot run ``cfg`` on ``grid``: a map with walls without the walls form, a lag other than 0
    (classic) or :data:`BOARD_LAGS`
    (pipelined), random ties or exploring starts on the classic learner's, and what
    :func:`qaccel.backends.learners.check_learner` refuses the pipelined learner's bitstream of the
    options ``info`` reports (:func:`~qaccel.backends.learners.check_board_options`; an INFO-like ``info``
    without them is a bitstream built without)."""
    if grid.has_walls and not info.walls:
        raise UserError(f"--map {grid.name}: a map with walls; this learner bitstream has the 2-bit environment of "
                        "maps without walls (docs/spec.md 11.1): build qaccel board build --learn --learner "
                        "pipelined with this map (its walls form)")
    if not info.pipelined:
        if cfg.lag:
            raise UserError(f"--lag {cfg.lag}: the board runs the classic learner, which is exact (lag 0); build "
                            "qaccel board build --learn --learner pipelined for --lag "
                            f"{BOARD_LAGS[1]} (docs/board.md)")
        for flag, value, plain in (("--ties", cfg.ties, "lowest"), ("--starts", cfg.starts, "fixed")):
            if value != plain:
                raise UserError(f"{flag} {value}: the board runs the classic learner, built without it; build "
                                f"{BOARD_BUILD} {flag} {value} (docs/board.md)")
        return
    if cfg.lag not in BOARD_LAGS:
        raise UserError(f"--lag {cfg.lag}: the pipelined learner's bitstream runs --lag "
                        f"{' or '.join(map(str, BOARD_LAGS))} (its 3-stage update pipeline, docs/board.md)")
    check_learner("pipelined", grid, cfg, BOARD_WALLS if info.walls else BOARD, info)
