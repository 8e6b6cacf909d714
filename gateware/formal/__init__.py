"""Formal verification of :class:`gateware.tops.thesis.QAccelerator`, :class:`gateware.learn.learner.QLearner` and
:class:`gateware.learn.eight.EightLearners` (docs/formal.md).

For verification only; nothing in the flow imports it. One idea per module:

=========================  ===================================================
module                     holds
=========================  ===================================================
:mod:`.config`             the property names (a)..(f) and the instance sizes
                           (:class:`FormalConfig`)
:mod:`.harness`            :class:`FormalHarness`: assumptions, monitors, the
                           properties' assertions, helper lemmas and covers
:mod:`.broken`             the deliberately broken blocks and
                           :data:`MUTATIONS`, the variants sby must refute
:mod:`.learner_harness`    the learner's properties and instance sizes,
                           :class:`LearnerHarness` and :class:`QUpdateHarness`
:mod:`.learner_broken`     the learner's broken blocks and
                           :data:`LEARNER_MUTATIONS`
:mod:`.eight_harness`   the eight-learner top's bounded checks,
                           :class:`EightHarness`
:mod:`.eight_broken`       the eight-learner top's broken subclasses and
                           :data:`EIGHT_MUTATIONS`
:mod:`.pipelined_harness`  the pipelined learner's properties, instance sizes
                           and :class:`PipelinedHarness`
:mod:`.pipelined_broken`   the pipelined learner's broken subclasses and
                           :data:`PIPELINED_MUTATIONS`
=========================  ===================================================

The harnesses build the real tops through their public verification hooks
(the ``blocks`` argument, :class:`gateware.tops.thesis.Blocks` and
:class:`gateware.learn.learner.LearnerBlocks`, and the ``registers`` / ``instances``
they set when elaborated); a broken eight-learner top is a subclass that
overrides one named sub-block (docs/formal.md, "Broken variants: one style").
Writing the ``.sby`` files and running yowasp-sby is a flow step, :mod:`qaccel.flow.formal`.
"""

from .broken import DEFAULT_MUTATION, MUTATIONS, Mutation, blocks_for
from .config import ALIASES, DEFAULT_CONFIG, PROPERTIES, FormalConfig, property_name
from .harness import FormalHarness
from .learner_broken import (LEARNER_DEFAULT_MUTATION, LEARNER_MUTATIONS, learner_blocks_for,
                             learner_mutation_name)
from .learner_harness import (LEARNER_DEFAULT_CONFIG, LEARNER_PROPERTIES, TOP_PROPERTIES,
                              LearnerFormalConfig, LearnerHarness, learner_property_name)
from .qupdate_harness import QUpdateHarness

__all__ = ["PROPERTIES", "ALIASES", "property_name", "FormalConfig", "DEFAULT_CONFIG",
           "Mutation", "MUTATIONS", "DEFAULT_MUTATION", "blocks_for", "FormalHarness",
           "LEARNER_PROPERTIES", "TOP_PROPERTIES", "learner_property_name", "LearnerFormalConfig",
           "LEARNER_DEFAULT_CONFIG", "LEARNER_MUTATIONS", "LEARNER_DEFAULT_MUTATION",
           "learner_mutation_name", "learner_blocks_for", "LearnerHarness", "QUpdateHarness"]
