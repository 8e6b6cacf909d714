# amaranth: UnusedElaboratable=no
"""Every gateware component converts to Verilog on its own.

The simulator does not check port directions, so a member declared with the
wrong flow (a block driving its own input) passes simulation and fails only
when the block is converted alone; this converts each one. A component added
to gateware/ without an entry in FACTORIES fails the first test.
"""

import importlib
import inspect
import pkgutil

import pytest
from amaranth.back import verilog
from amaranth.hdl import signed
from amaranth.lib import data, wiring

import gateware
from gateware.link import board
from gateware.blocks import counters
from gateware.ecc import code as ecc
from gateware.learn import epsilon_schedule
from gateware.link import frames
from gateware.link import host_link
from gateware.learn import eight as eight_learners
from gateware.learn import learner
from gateware.learn import pipelined
from gateware.learn import table_ram
from gateware.learn import stand_ins
from gateware.learn import conveyor as conveyor_learner
from sw.conveyor import ConveyorConfig
from gateware.link import crossing as link_crossing
from gateware.learn import q_update
from gateware.learn import qtable_memory
from gateware.learn import row_argmax
from gateware.learn import tie_break
from gateware.blocks import start_draw
from gateware.link import serial_io
from gateware.link import uart
from gateware.blocks import wide_counter
from gateware.formal import broken, learner_broken, pipelined_broken

#: class name -> a function building a representative instance.
FACTORIES = {
    "EnvSRAM": lambda: gateware.EnvSRAM(4, 4, sync_read=True),
    "ActionSRAM": lambda: gateware.ActionSRAM(4, 4, 4, 14, sync_read=True),
    "StepCounter": lambda: gateware.StepCounter(8),
    "EpisodeCounter": lambda: gateware.EpisodeCounter(8),
    "EqualityComparator": lambda: gateware.EqualityComparator(8),
    "CoordUnit": lambda: gateware.CoordUnit(5, 7, 8),
    "PRNG": lambda: gateware.PRNG(),
    "EpsilonGreedy": lambda: gateware.EpsilonGreedy(8),
    "Slip": lambda: gateware.Slip(4),
    "QAccelerator": lambda: gateware.QAccelerator(4, 4, 4, 14),
    "PipelinedAccelerator": lambda: gateware.PipelinedAccelerator(5, 7, 8, 14),
    "TwoAgentAccelerator": lambda: gateware.TwoAgentAccelerator(5, 7, 8, 14),
    "_Counter": lambda: counters._Counter(3),
    "SerialIO": lambda: serial_io.SerialIO(gateware.EqualityComparator(3)),
    "RowArgmax": lambda: row_argmax.RowArgmax(8, 5),
    "TieBreak": lambda: tie_break.TieBreak(8, 5),
    "StartDraw": lambda: start_draw.StartDraw(5, 7),
    "QUpdate": lambda: q_update.QUpdate(16),
    "EpsilonSchedule": lambda: epsilon_schedule.EpsilonSchedule(),
    "QTableMemory": lambda: qtable_memory.QTableMemory(3, 5, 4, 9),
    "QLearner": lambda: learner.QLearner(4, 4, 4, 16),
    "EightLearners": lambda: eight_learners.EightLearners(3, 5, 8, 12, episode_bits=9, step_bits=6),
    "Banks": lambda: importlib.import_module("gateware.blocks.banks").Banks(3, data.ArrayLayout(signed(9), 4), []),
    "PipelinedLearner": lambda: pipelined.PipelinedLearner(3, 5, 8, 12, episode_bits=9, step_bits=6, stages=5),
    "TableRAM": lambda: table_ram.TableRAM(3, 5, 4, 9),
    # the flow's learner sweep: stand-ins for memories that the SRAM macro model makes macros
    "RowStandIn": lambda: stand_ins.RowStandIn(4, data.ArrayLayout(signed(9), 4)),
    "TableRAMStandIn": lambda: stand_ins.TableRAMStandIn(3, 5, 4, 9),
    "EnvSRAMStandIn": lambda: stand_ins.EnvSRAMStandIn(4, 4),
    # the conveyor case (docs/spec.md 13.7)
    "ConveyorLearner": lambda: conveyor_learner.ConveyorLearner(ConveyorConfig.make(episodes=3, rows=3, cols=2,
                                                                                     max_moves=4, view=1)),
    "DoubleQLearner": lambda: importlib.import_module("gateware.learn.double").DoubleQLearner(2, 3, 8, 4, 4, [0, 1, 3] + [2] * 5),
    # The board design (issue 13): UART, frames, the host link, the whole board core.
    "UARTRx": lambda: uart.UARTRx(104),
    "UARTTx": lambda: uart.UARTTx(104),
    "FrameReceiver": lambda: frames.FrameReceiver(1000),
    "QuietTimer": lambda: frames.QuietTimer(5000),
    "WideCounter": lambda: wide_counter.WideCounter(32, 1),
    "FrameSender": lambda: frames.FrameSender(),
    "HostLink": lambda: host_link.HostLink(gateware.QAccelerator(4, 4, 4, 14, trace=False), 12_000_000, 104, 1000),
    "LinkCrossing": lambda: link_crossing.LinkCrossing(learner.QLearner(4, 4, 4, 16, trace=False)),
    "BoardDesign": lambda: board.BoardDesign(4, 4, 4, 14, clk_hz=12_000_000, divisor=104, timeout=1000),
    "EccEncoder": lambda: ecc.EccEncoder("secded", 16),
    "EccDecoder": lambda: ecc.EccDecoder("secded", 16),
    # The deliberately broken blocks of the formal proofs (gateware/formal/broken.py).
    "NoBumpCoordUnit": lambda: broken.NoBumpCoordUnit(5, 7, 8),
    "LateComparator": lambda: broken.LateComparator(8),
    "HalfRateStepCounter": lambda: broken.HalfRateStepCounter(8),
    "RepeatingEpisodeCounter": lambda: broken.RepeatingEpisodeCounter(8),
    "TruncatedSeedPRNG": lambda: broken.TruncatedSeedPRNG(),
    "RotatePRNG": lambda: broken.RotatePRNG(),
    # ... and of the learner's (gateware/formal/learner_broken.py).
    "StayPutCoordUnit": lambda: learner_broken.StayPutCoordUnit(5, 7, 8),
    "SkippingStepCounter": lambda: learner_broken.SkippingStepCounter(8),
    "NoFloorEpsilonSchedule": lambda: learner_broken.NoFloorEpsilonSchedule(),
    "WrappingQUpdate": lambda: learner_broken.WrappingQUpdate(16),
    "NarrowQUpdate": lambda: learner_broken.NarrowQUpdate(16),
    # ... and of the pipelined learner's (gateware/formal/pipelined_broken.py).
    "NoFloorTwoCycleSchedule": lambda: pipelined_broken.NoFloorTwoCycleSchedule(two_cycle=True),
}


def _components():
    """{class name: class} of every wiring.Component defined in a gateware module (private ones too)."""
    found = {}
    for info in pkgutil.walk_packages(gateware.__path__, "gateware."):
        mod = importlib.import_module(info.name)
        for name, obj in inspect.getmembers(mod, inspect.isclass):
            if issubclass(obj, wiring.Component) and obj.__module__ == mod.__name__ \
                    and not inspect.isabstract(obj) and obj.__dict__.get("elaborate"):
                found[name] = obj
    return found


def test_every_component_has_a_factory():
    missing = sorted(set(_components()) - set(FACTORIES))
    assert not missing, f"add these components to FACTORIES: {missing}"


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_converts_alone(name):
    dut = FACTORIES[name]()
    text = verilog.convert(dut, name=name.lower(), emit_src=False)
    assert f"module {name.lower()}" in text
