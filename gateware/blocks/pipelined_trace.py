"""The pipelined learner's per-cycle debug outputs (:class:`gateware.learn.pipelined.PipelinedLearner`'s
``trace``; docs/spec.md 9.9); here so that the learner's module stays within its 500 lines."""

from amaranth.hdl import signed
from amaranth.lib import wiring
from amaranth.lib.wiring import Out

from qaccel.actions import action_set


def pipelined_trace_signature(mm, n_actions, q_bits, episode_bits, step_bits):
    """The per-cycle debug outputs of the pipelined learner (all ``Out``) for the memory map ``mm``,
    ``n_actions`` actions, W = ``q_bits`` and the counter widths ``episode_bits``, ``step_bits``."""
    abits = action_set(n_actions).bits
    return wiring.Signature({
        "valid": Out(1), "episode": Out(episode_bits), "step": Out(step_bits),
        "a": Out(mm.row_bits), "b": Out(mm.col_bits), "chosen": Out(abits), "executed": Out(abits),
        "stall": Out(1),
        "w_valid": Out(1), "w_addr": Out(mm.addr_bits), "w_entry": Out(abits), "w_value": Out(signed(q_bits)),
    })
