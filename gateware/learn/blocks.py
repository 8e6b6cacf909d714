"""The verification hook of :class:`gateware.learn.learner.QLearner`: the factories of its blocks."""

from dataclasses import dataclass
from typing import Callable

from gateware.blocks.action_sram import ActionSRAM
from gateware.blocks.comparator import EqualityComparator
from gateware.blocks.coord_unit import CoordUnit
from gateware.blocks.counters import EpisodeCounter, StepCounter
from gateware.blocks.env_sram import EnvSRAM
from gateware.learn.epsilon_schedule import EpsilonSchedule
from gateware.blocks.epsilon_greedy import EpsilonGreedy
from gateware.blocks.prng import PRNG
from gateware.learn.q_update import QUpdate
from gateware.learn.qtable_memory import QTableMemory
from gateware.learn.row_argmax import RowArgmax
from gateware.blocks.slip import Slip
from gateware.blocks.start_draw import StartDraw
from gateware.learn.tie_break import TieBreak


@dataclass(frozen=True)
class LearnerBlocks:
    """The classes (or any factories) :class:`QLearner` builds its blocks with.

    A verification hook, as :class:`gateware.tops.thesis.Blocks` is for the inference
    top: the default is the real blocks; a test or a formal harness replaces
    one by passing, say, ``LearnerBlocks(now_update=MyUpdate)``. One field per
    block instance, named as its submodule, called with the real class's
    arguments: ``env_sram(rows, cols, env_init)``, ``q_memory(rows, cols,
    n_actions, q_bits, q_init)``, ``policy_sram(rows, cols, n_actions,
    q_bits)``, ``row_argmax(n_actions, q_bits)``, ``late_update(q_bits[, alpha, gamma])``,
    ``now_update(q_bits[, alpha, gamma])``, ``epsilon_schedule()``, ``prng()``,
    ``policy(n_actions)``, ``slip(n_actions)``, ``coord_unit(rows, cols,
    n_actions)``, ``step_counter(step_bits)``, ``episode_counter(episode_bits)``,
    ``cmp_obstacle(2)``, ``cmp_goal(2)``, ``cmp_step_limit(step_bits)``,
    ``cmp_last_episode(episode_bits)``; only in a learner with ``random_ties``: ``tie_break(n_actions,
    q_bits)``; only with ``random_starts``: ``start_draw(rows, cols)``. With ``walls`` the environment
    SRAM gets ``tile_bits=3`` as a keyword.
    """

    env_sram: Callable = EnvSRAM
    q_memory: Callable = QTableMemory
    policy_sram: Callable = ActionSRAM
    row_argmax: Callable = RowArgmax
    late_update: Callable = QUpdate
    now_update: Callable = QUpdate
    epsilon_schedule: Callable = EpsilonSchedule
    prng: Callable = PRNG
    policy: Callable = EpsilonGreedy
    slip: Callable = Slip
    coord_unit: Callable = CoordUnit
    step_counter: Callable = StepCounter
    episode_counter: Callable = EpisodeCounter
    cmp_obstacle: Callable = EqualityComparator
    cmp_goal: Callable = EqualityComparator
    cmp_step_limit: Callable = EqualityComparator
    cmp_last_episode: Callable = EqualityComparator
    tie_break: Callable = TieBreak
    start_draw: Callable = StartDraw


#: The registers :class:`QLearner` exposes after elaboration (``learner.registers[name]``).
REGISTERS = ("a", "b", "running", "sweeping", "sweep_addr", "started", "saturated", "bubble", "last_done",
             "l_valid", "l_addr", "l_entry", "l_q", "l_rho", "l_kind", "l_mrow")
