"""``metrics.json``: one flat JSON object of named figures, with their units.

Every run of ``qaccel synth`` and ``qaccel flow`` writes ``metrics.json``
beside ``report.json`` (``qaccel study`` beside ``study.json``). Names follow
OpenROAD's METRICS2.1 convention
(``category__subject__measure``, as OpenLane 2 writes them) where one exists;
qaccel's own figures start with ``qaccel__``. The object also holds
``"units"``: a dict from each metric written to its unit.

:data:`METRICS` is the one list of names: :func:`write_metrics` refuses any
other, so a name, once written, stays stable for the tools that read it. To
add a figure, add its row here (and to ``docs/metrics.md``); a family indexed by a number
(a study's points) is registered name by name up to a stated maximum with :func:`indexed`.
"""

import json
from pathlib import Path

from qaccel.ecc import MODES as ECC_MODES
from qaccel.report.ecc import cost_metrics
from qaccel.synth import FPGA_DEVICES
from qaccel import toolchain

#: Accelerator steps per clock cycle with a consumer that is always ready
#: (docs/spec.md section 8.2: one cycle per step, plus 2 per run).
STEPS_PER_CYCLE = 1


def _fpga_rows():
    rows = {}
    for device in FPGA_DEVICES:
        d = device.replace("-", "_")
        rows[f"fpga__{d}__lut__count"] = ("count", f"{device}: LUT4s of the design (a serial I/O wrapper excluded)")
        rows[f"fpga__{d}__ff__count"] = ("count", f"{device}: flip-flops of the design (wrapper excluded)")
        rows[f"fpga__{d}__bram__count"] = ("count", f"{device}: block RAMs used")
        rows[f"fpga__{d}__fmax__mhz"] = ("MHz", f"{device}: nextpnr's achieved Fmax of the slowest clock "
                                                "(null: no register-to-register path)")
        rows[f"qaccel__pipelined__{d}__fmax__mhz"] = ("MHz", f"{device}: nextpnr's Fmax of the pipelined top "
                                                             "(flow)")
        rows[f"qaccel__pipelined__{d}__bram__count"] = ("count", f"{device}: block RAMs of the pipelined top (flow)")
        rows[f"qaccel__two_agent__{d}__fmax__mhz"] = ("MHz", f"{device}: nextpnr's Fmax of the two-agent top (flow)")
        rows[f"qaccel__two_agent__{d}__bram__count"] = ("count", f"{device}: block RAMs of the two-agent top (flow)")
    return rows


def _ecc_rows():
    """Memory protection (docs/spec.md section 10): each code's cost, and the fault campaigns' rates."""
    rows = {"qaccel__ecc__mode": ("code", "the code of this design's memories: 0 none, 1 parity, 2 secded")}
    for mode in ECC_MODES:
        for prefix, what in (("qaccel__ecc", "the accelerator"), ("qaccel__learn__ecc", "the learner")):
            rows[f"{prefix}__{mode}__instance__area"] = ("um^2", f"OSU018 cell area of {what} with code {mode}")
            rows[f"{prefix}__{mode}__flip_flop__count"] = ("count", f"flip-flops of {what} with code {mode}")
            rows[f"{prefix}__{mode}__fmax__mhz"] = ("MHz", f"OpenSTA Fmax of {what} with code {mode}")
        for bits in (1, 2):
            for outcome in ("masked", "corrected", "detected", "silent"):
                rows[f"qaccel__faults__{mode}__{bits}bit__{outcome}__rate"] = (
                    "fraction", f"flow's fault campaign, code {mode}, {bits}-bit upsets: share {outcome}")
            rows[f"qaccel__faults__{mode}__{bits}bit__unexpected__count"] = (
                "count", f"flow's fault campaign, code {mode}, {bits}-bit upsets: outcomes the code cannot give")
    return rows


#: The most points a study's ``metrics.json`` names: ``<i>`` of the study rows is 0 .. STUDY_POINTS - 1
#: (``qaccel study`` refuses more ``--values`` / ``--densities``; docs/metrics.md, "Studies").
STUDY_POINTS = 100


def indexed(pattern, unit, description, **placeholders):
    """Rows of :data:`METRICS` for an indexed family: ``pattern`` (a name with ``<key>`` placeholders,
    as docs/metrics.md writes the row) once for every combination of the values of ``placeholders``
    (key -> values, e.g. ``i=range(STUDY_POINTS)``); ``description`` may name ``{key}``. Every name
    is registered, so :func:`write_metrics` still refuses any other (an index past the last one)."""
    rows = {pattern: description}
    for key, values in placeholders.items():
        rows = {name.replace(f"<{key}>", str(v)): what.replace(f"{{{key}}}", str(v))
                for name, what in rows.items() for v in values}
    return {name: (unit, what) for name, what in rows.items()}


def _study_rows():
    """``qaccel study`` (docs/spec.md section 12): the study's settings, then each point ``<i>`` (in the
    order of study.json's ``points``) and its two measures."""
    rows = {"qaccel__study__points": ("count", "points of the study (swept values, densities, 2 for transfer)"),
            "qaccel__study__seeds": ("count", "runs a point, seeded 1 .. seeds"),
            "qaccel__study__episodes": ("episodes", "episodes of every run"),
            "qaccel__study__every": ("episodes", "episodes between two checkpoints"),
            "qaccel__study__optimal": ("fraction", "policy convergence: the fraction of optimal starts asked"),
            "qaccel__study__q_tol": ("reward", "value convergence: the largest |Q change| allowed")}
    i = {"i": range(STUDY_POINTS)}
    rows.update(indexed("qaccel__study__point__<i>__x", "1", "point {i}: its x (the swept value; obstacles: "
                        "the mean number of walls; transfer: 0 from zero, 1 transferred)", **i))
    rows.update(indexed("qaccel__study__point__<i>__density", "fraction", "point {i} of study obstacles: "
                        "the wall density of its maps", **i))
    for measure, what in (("policy", "policy"), ("value", "value")):
        for stat in ("mean", "min", "max"):
            rows.update(indexed(f"qaccel__study__point__<i>__{measure}__episodes__{stat}", "episodes",
                                f"point {{i}}: {stat} episodes to {what} convergence over the seeds that "
                                "converged (null: none did)", **i))
        rows.update(indexed(f"qaccel__study__point__<i>__{measure}__reached", "count",
                            f"point {{i}}: seeds whose run reached {what} convergence", **i))
    return rows


#: The most points ``qaccel flow --sweep``'s learner sweep names in its ``metrics.json`` (``<i>`` is
#: 0 .. LSWEEP_POINTS - 1; :func:`qaccel.flow.learner_sweep.check_sides` refuses more sides): the
#: study's bound, so that ``<i>`` in docs/metrics.md means 0 .. 99 in every family.
LSWEEP_POINTS = STUDY_POINTS


def _lsweep_rows():
    """``qaccel flow --sweep``'s pipelined learner sweep (:mod:`qaccel.flow.learner_sweep`): each point
    ``<i>`` in the order of learner_sweep.json."""
    i = {"i": range(LSWEEP_POINTS)}
    rows = {"qaccel__lsweep__points": ("count", "points (map sides) of the pipelined learner sweep")}
    for name, unit, what in (
            ("states", "count", "states of point {i}'s map (side x side)"),
            ("actions", "count", "actions of point {i}"),
            ("logic__area", "um^2", "point {i}: OSU018 cell area of the learner, the memory stand-ins' storage "
                                    "blocks subtracted (flip-flop memories included)"),
            ("ff_memory__area", "um^2", "point {i}: of which the memory blocks kept as flip-flops"),
            ("macro__area", "um^2", "point {i}: SRAM macro model's area of the memories that are macros (apart)"),
            ("macro__count", "count", "point {i}: macros of the model"),
            ("fmax__mhz", "MHz", "point {i}: OpenSTA Fmax of the logic (macros' timing not included)"),
            ("clock__mhz", "MHz", "point {i}: the learner clock, the lower of that Fmax and the macros' model clock"),
            ("updates_per_second", "updates/s", "point {i}: one update a cycle (lagged mode) at the learner clock"),
            ("bram__updates_per_second", "updates/s", "point {i}: one update a cycle at the logic's Fmax, with "
                                                      "block RAM that keeps up (assumed)"),
            ("synth__seconds", "s", "point {i}: wall time of its synthesis")):
        rows.update(indexed(f"qaccel__lsweep__point__<i>__{name}", unit, what, **i))
    return rows


#: name -> (unit, description). Filled by: synth = :func:`metrics_from_synth` (and
#: :func:`metrics_from_learner_synth`); flow = ``qaccel flow``; place and route =
#: :func:`qaccel.layout.report.metrics` (``qaccel layout``); study = :func:`study_metrics`
#: (``qaccel study``). A family of names (one a device, a code, a study point) is registered name by
#: name: ``_fpga_rows``, ``_ecc_rows``, :func:`indexed`.
METRICS = {
    # synthesis (qaccel synth, qaccel flow)
    "design__instance__count": ("count", "standard cells of the OSU018 netlist (hierarchical, no fanout buffers)"),
    "design__instance__area": ("um^2", "cell area of those cells (no wires, no pads)"),
    "design__instance__count__class:sequential_cell": ("count", "sequential cells among those cells "
                                                       "(= synth__flip_flop__count: the design has no latches)"),
    "design__instance__area__class:sequential_cell": ("um^2", "their cell area"),
    "synth__flip_flop__count": ("count", "flip-flops of the OSU018 netlist (memories are flip-flops here)"),
    "qaccel__generic__cell__count": ("count", "cells of Yosys's generic gate netlist"),
    "qaccel__transistor__count": ("count", "transistor estimate (Yosys stat -tech cmos on the generic netlist)"),
    "qaccel__fanout_buffer__count": ("count", "buffers added to the STA netlist for nets of more than 8 loads"),
    "qaccel__sta_netlist__area": ("um^2", "cell area of the STA netlist (with those buffers)"),
    "timing__setup__ws": ("ns", "worst setup slack at the STA clock period (OpenSTA)"),
    "timing__setup__wns": ("ns", "worst negative setup slack (0 when every path meets the clock)"),
    "timing__setup__tns": ("ns", "total negative setup slack"),
    "qaccel__sta__clock_period": ("ns", "clock period of the STA run (Fmax does not depend on it)"),
    "qaccel__fmax__mhz": ("MHz", "Fmax from OpenSTA: 1000 / (clock period - worst slack), typical corner"),
    "qaccel__critical_path__logic_levels": ("count", "cells on the worst setup path"),
    "qaccel__steps_per_cycle": ("steps/cycle", "accelerator steps per clock cycle (always-ready consumer)"),
    "qaccel__steps_per_second": ("steps/s", "steps per cycle x Fmax"),
    "qaccel__synth__seconds": ("s", "wall time of the synthesis run"),
    **_fpga_rows(),
    **_ecc_rows(),
    # qaccel flow
    "qaccel__backends__equal_to_model": ("bool", "1 if every hardware run of the flow gave the model's records "
                                                 "(learning runs included)"),
    "qaccel__backend_runs__count": ("count", "hardware runs compared with the model (thesis and learning runs "
                                             "included)"),
    "qaccel__backend_runs__mismatch__count": ("count", "of which gave records other than the model's"),
    "qaccel__greedy__success": ("fraction", "success rate of the 5 greedy deterministic episodes"),
    "qaccel__slippery__success": ("fraction", "success rate of the flow's slippery run (amaranth backend)"),
    "qaccel__thesis__slippery_success": ("fraction", "thesis Fig 3.9 table, 10,000 slippery episodes on "
                                                     "hardware (Icarus)"),
    "qaccel__thesis__gymnasium_success": ("fraction", "the same table in Gymnasium FrozenLake-v1"),
    "qaccel__thesis__equal_to_model": ("bool", "1 if those 10,000 hardware records equal the model's"),
    "qaccel__static__instance__area": ("um^2", "cell area without the PRNG, epsilon-greedy and slip blocks"),
    "qaccel__static__fmax__mhz": ("MHz", "OpenSTA Fmax without those blocks"),
    "qaccel__pipelined__instance__area": ("um^2", "OSU018 cell area of the pipelined top (docs/spec.md 4.2)"),
    "qaccel__pipelined__fmax__mhz": ("MHz", "OpenSTA Fmax of the pipelined top"),
    "qaccel__pipelined__equal_to_model": ("bool", "the pipelined top equals the model on Icarus, Verilator "
                                                   "and the gate-level netlist (slippery run)"),
    "qaccel__two_agent__instance__area": ("um^2", "OSU018 cell area of the two-agent top (docs/spec.md 4.3)"),
    "qaccel__two_agent__fmax__mhz": ("MHz", "OpenSTA Fmax of the two-agent top"),
    "qaccel__two_agent__equal_to_model": ("bool", "the two-agent top equals the model (both agents) on Icarus, "
                                                     "Verilator and the gate-level netlist (slippery run)"),
    "qaccel__train__seconds": ("s", "wall time of training the Q-table (absent when a table was given)"),
    "qaccel__paths__optimal_fraction": ("fraction", "share of the free cells that can reach E whose greedy path "
                                                    "is a shortest one (docs/spec.md 11.4; null: none can)"),
    "qaccel__paths__starts": ("count", "free cells, each the start of a greedy path"),
    "qaccel__paths__reachable": ("count", "of which can reach E (breadth-first)"),
    "qaccel__paths__failed": ("count", "of which have a greedy path that fails (an obstacle, a loop, the step limit)"),
    "qaccel__flow__seconds": ("s", "wall time of the whole flow"),
    # on-chip learning (qaccel synth --learn: the first; qaccel flow on thesis4x4: all)
    "qaccel__learn__fmax__mhz": ("MHz", "Fmax of the learning accelerator (OpenSTA)"),
    "qaccel__learn__updates_per_cycle": ("updates/cycle", "Q updates per clock cycle of the learning accelerator: "
                                                          "steps / cycles of the flow's hardware learning run"),
    "qaccel__learn__updates_per_second": ("updates/s", "Q updates per second at its Fmax (updates per cycle x Fmax)"),
    "qaccel__learn__instance__area": ("um^2", "cell area of the learning accelerator (OSU018, no wires, no pads)"),
    "qaccel__learn__flip_flop__count": ("count", "flip-flops of the learning accelerator"),
    "qaccel__learn__bubble__count": ("count", "cycles without a step in the hardware learning run "
                                              "(cycles - steps - depth - 1)"),
    "qaccel__learn__equal_to_model": ("bool", "1 if every on-chip learning run of the flow (Icarus, gate level, "
                                              "dynamic environment) gave the model's records, table, policy "
                                              "and saturation flag"),
    "qaccel__learn__iverilog__seconds": ("s", "wall time of the hardware learning run under Icarus"),
    "qaccel__learn__policy_success": ("fraction", "learned table (q / 2^F), 10,000 slippery episodes on the "
                                                  "inference hardware (Icarus)"),
    "qaccel__learn__policy_gymnasium_success": ("fraction", "the learned table in Gymnasium FrozenLake-v1"),
    "qaccel__learn__trainer_policy_success": ("fraction", "the float trainer's table, the same 10,000 episodes "
                                                          "on the inference hardware"),
    "qaccel__learn__best_success": ("fraction", "best success of any greedy table on the map within the step "
                                                "limit (dynamic programming)"),
    "qaccel__learn__agents": ("count", "learners of the synthesised learning top (8: qaccel synth --learn --agents 8)"),
    # the pipelined learner (docs/spec.md section 9.9; bench/learners.py on the thesis run)
    "qaccel__plearn__fmax__mhz": ("MHz", "OpenSTA Fmax of the pipelined learner, 3 update stages (plearner_top)"),
    "qaccel__plearn__instance__area": ("um^2", "its OSU018 cell area (its tables in flip-flops)"),
    "qaccel__plearn__exact__updates_per_cycle": ("updates/cycle", "steps / cycles of its exact (--lag 0) thesis run"),
    "qaccel__plearn__exact__updates_per_second": ("updates/s", "exact updates per second at its Fmax"),
    "qaccel__plearn__lagged__fmax__mhz": ("MHz", "OpenSTA Fmax of the pipelined learner with 5 update stages"),
    "qaccel__plearn__lagged__instance__area": ("um^2", "its OSU018 cell area"),
    "qaccel__plearn__lagged__updates_per_cycle": ("updates/cycle", "steps / cycles of its --lag 5 thesis run"),
    "qaccel__plearn__lagged__updates_per_second": ("updates/s", "lagged updates per second at its Fmax"),
    "qaccel__plearn__exact__policy_success": ("fraction", "greedy success of the exact run's table, 10,000 "
                                                          "slippery episodes (the model, seed 12345)"),
    "qaccel__plearn__lagged__policy_success": ("fraction", "the same for the --lag 5 run's table"),
    "qaccel__plearn__equal_to_model": ("bool", "every run of the bench equal to the model of its lag"),
    # its memories as GF180MCU SRAM macros (qaccel synth --learn --learner pipelined; docs/sram.md): apart
    # from the cell area, never added to it
    "qaccel__plearn__macro__area": ("um^2", "SRAM macro model's area of the memories that are macros (0: none)"),
    "qaccel__plearn__macro__count": ("count", "macros of that model"),
    "qaccel__plearn__macro__fmax__mhz": ("MHz", "the learner clock the macros allow: 1 / (2 Tcyc) for the 1R1W Q "
                                                     "table, 1 / Tcyc for the environment (null: no macro)"),
    "qaccel__plearn__macro__read__ns": ("ns", "the macros' clock to Q (null: no macro)"),
    "qaccel__plearn__macro__read__pj": ("pJ", "energy of one read of every macro memory's word"),
    "qaccel__plearn__macro__write__pj": ("pJ", "energy of one write of every macro memory's word"),
    "qaccel__plearn__memory__area": ("um^2", "OSU018 cell area of the memory blocks (q_ram, env_sram) as flip-flops"),
    "qaccel__plearn__ff_memory__area": ("um^2", "of which the memories that stay flip-flops under the model"),
    "qaccel__plearn__logic__area": ("um^2", "OSU018 cell area without the memory blocks"),
    # the conveyor case's accelerator (docs/spec.md 13.7; qaccel conveyor --synth: metrics_from_conveyor_synth)
    "qaccel__conveyor__fmax__mhz": ("MHz", "OpenSTA Fmax of the conveyor accelerator (ConveyorLearner)"),
    "qaccel__conveyor__instance__area": ("um^2", "its OSU018 cell area (both tables in flip-flops)"),
    "qaccel__conveyor__flip_flop__count": ("count", "its flip-flops"),
    "qaccel__conveyor__view": ("cells", "the view V of the synthesised design (each offset clamped to -V..V)"),
    "qaccel__conveyor__table__bits": ("bits", "bits of its two Q tables (arm and part rows x 4 x W)"),
    "qaccel__conveyor__cycles_per_step": ("cycles/step", "cycles of one step of both agents (worker draws apart)"),
    "qaccel__conveyor__steps_per_second": ("steps/s", "steps of both agents per second at its Fmax (draws apart)"),
    # the eight-learner top (docs/spec.md section 9.7; qaccel flow on thesis4x4)
    "qaccel__eight__runs": ("count", "runs of the flow's eight-learner job (each the thesis training run)"),
    "qaccel__eight__fmax__mhz": ("MHz", "OpenSTA Fmax of the eight-learner top"),
    "qaccel__eight__updates_per_cycle": ("updates/cycle", "updates (all runs) / cycles of its hardware "
                                                           "learning job"),
    "qaccel__eight__updates_per_second": ("updates/s", "exact Q updates per second at its Fmax"),
    "qaccel__eight__instance__area": ("um^2", "cell area of the eight-learner top (OSU018, no wires, no pads)"),
    "qaccel__eight__flip_flop__count": ("count", "flip-flops of the eight-learner top"),
    "qaccel__eight__equal_to_model": ("bool", "every run's records and table equal its model run, "
                                               "and the best table's run on the inference hardware the model's"),
    "qaccel__eight__verilator__seconds": ("s", "wall time of its hardware learning run (Verilator)"),
    "qaccel__eight__policy_success": ("fraction", "the best of the job's learned tables, 10,000 slippery "
                                                   "episodes on the inference hardware"),
    # its memories as GF180MCU SRAM macros (qaccel synth --learn --agents 8; docs/sram.md): apart from the
    # cell area, never added to it
    "qaccel__eight__macro__area": ("um^2", "SRAM macro model's area of its memories that are macros (0: none)"),
    "qaccel__eight__macro__count": ("count", "macros of that model"),
    "qaccel__eight__macro__fmax__mhz": ("MHz", "the top's clock the macros allow: 1 / (2 Tcyc) for the 1R1W Q "
                                                "banks, 1 / Tcyc for the environment (null: no macro)"),
    "qaccel__eight__macro__read__ns": ("ns", "the macros' clock to Q (null: no macro)"),
    "qaccel__eight__macro__read__pj": ("pJ", "energy of one read of every macro memory's word"),
    "qaccel__eight__macro__write__pj": ("pJ", "energy of one write of every macro memory's word"),
    "qaccel__eight__memory__area": ("um^2", "OSU018 cell area of its memory blocks (qbanks, env[, env_here])"),
    "qaccel__eight__ff_memory__area": ("um^2", "of which the memories that stay flip-flops under the model"),
    "qaccel__eight__logic__area": ("um^2", "OSU018 cell area without the memory blocks"),
    "qaccel__dynamic__target": ("fraction", "dynamic environment: the success over a sliding window of "
                                            "1,000 episodes to reach"),
    "qaccel__dynamic__best_success": ("fraction", "best success of any greedy table on the second map "
                                                  "(dynamic programming)"),
    "qaccel__dynamic__continued__episodes": ("count", "episodes until the target, learning on from the first "
                                                      "map's table (null: not within the run)"),
    "qaccel__dynamic__scratch__episodes": ("count", "episodes until the target, learning the second map from "
                                                    "zero (null: not within the run)"),
    # a real board (qaccel board build; docs/board.md)
    "qaccel__board__clock__mhz": ("MHz", "board build: the accelerator's clock (the PLL's output, or the board "
                                          "clock)"),
    "qaccel__board__link_clock__mhz": ("MHz", "board build: the UART's and host link's clock (the board's "
                                               "oscillator)"),
    "qaccel__board__link_fmax__mhz": ("MHz", "board build: nextpnr's achieved Fmax of the link's clock"),
    "qaccel__board__fmax__mhz": ("MHz", "board build: nextpnr's achieved Fmax of that clock (UART, host link "
                                        "and accelerator placed together)"),
    "qaccel__board__timing_met": ("bool", "board build: 1 if both clocks' Fmax are at least the clocks"),
    "qaccel__board__logic_cell__count": ("count", "board build: logic cells used (ICESTORM_LC / TRELLIS_COMB)"),
    "qaccel__board__bram__count": ("count", "board build: block RAMs used (the host link's frame buffer and the "
                                            "core's memories)"),
    "qaccel__board__spram__count": ("count", "board build: iCE40 SPRAMs used (the pipelined learner's Q table "
                                             "in its single-port form; 0 otherwise)"),
    "qaccel__board__uart__baud": ("baud", "board build: the UART's rate (clock / divisor)"),
    "qaccel__board__records_per_second": ("records/s", "board build: records the UART carries per second "
                                                       "(10 bits a byte, one record frame each)"),
    "qaccel__board__load_env__seconds": ("s", "board build: wire time of loading the environment memory "
                                              "(WRITE frames and their replies)"),
    "qaccel__board__load_policy__seconds": ("s", "board build: wire time of loading the policy memory"),
    "qaccel__board__load_q__seconds": ("s", "learner board build: wire time of loading the Q-table (WRITE_Q)"),
    "qaccel__board__build__seconds": ("s", "board build: wall time of synthesis, place and route and packing"),
    # place and route (qaccel layout, qaccel/layout/)
    "design__die__area": ("um^2", "die area after placement (core plus the pin margin; no pad ring)"),
    "design__core__area": ("um^2", "core area: the bounding box of the placed rows"),
    "design__instance__utilization": ("fraction", "cell area / core area"),
    "route__wirelength": ("um", "routed length of the signal nets (qrouter, from the routed DEF)"),
    "route__vias": ("count", "vias of the signal nets"),
    "qaccel__route__via_repairs": ("count", "qrouter's off-grid via opens repaired in the routed DEF before DRC and LVS"),
    "magic__drc_error__count": ("count", "DRC errors magic finds in the routed layout"),
    "design__lvs_error__count": ("count", "LVS errors netgen finds (layout extraction vs the synthesised netlist)"),
    "qaccel__route__fmax__mhz": ("MHz", "post-route Fmax (OpenSTA with the routed wires' parasitics, "
                                        "propagated clock)"),
    "qaccel__route__parasitic_cap": ("pF", "total wire capacitance of qrouter's RC extraction"),
    "power__internal__total": ("mW", "internal power of the core at qaccel__power__clock__mhz (OpenSTA)"),
    "power__switching__total": ("mW", "switching power of the core's cell-driven nets at that clock"),
    "power__leakage__total": ("mW", "leakage power of the core"),
    "power__total": ("mW", "internal + switching + leakage"),
    "qaccel__power__clock__mhz": ("MHz", "the clock of the power figures (the thesis's 62.5 MHz)"),
    "qaccel__power__fmax__total": ("mW", "power__total at the post-route Fmax"),
    "qaccel__power__clock_pins": ("mW", "the flip-flops' clock-pin power at that clock (activity 0): a floor"),
    "qaccel__power__input_nets": ("mW", "switching power of the input-port nets (charged from the pins: I/O side)"),
    "qaccel__energy_per_step__pj": ("pJ", "core energy per accelerator step (power / steps per second)"),
    "qaccel__gate_run__equal_to_model": ("bool", "1 if the gate-level run of the laid-out netlist (the power "
                                                 "run) gave the model's records"),
    "qaccel__layout__seconds": ("s", "wall time of the layout run"),
    # studies (qaccel study: study_metrics)
    **_study_rows(),
    # qaccel flow --sweep's pipelined learner sweep (qaccel.flow.learner_sweep.lsweep_metrics)
    **_lsweep_rows(),
}


#: Renamed metric prefixes, old -> new (one name per concept: docs/architecture.md). Every metric of a
#: new prefix is also written under its old name, with the same value and unit, for one release
#: (qaccel 0.2; docs/metrics.md "Renamed names"), so that readers of the old names keep working.
RENAMED_PREFIXES = {"qaccel__learn8__": "qaccel__eight__", "qaccel__interleaved__": "qaccel__two_agent__"}


def old_name(name):
    """The old name a metric is also written under (None if it was not renamed)."""
    for old, new in RENAMED_PREFIXES.items():
        if name.startswith(new):
            return old + name[len(new):]
    return None


def write_metrics(path, values):
    """Write ``values`` (metric name -> number, bool or None) to ``path`` with their units and, under
    ``"tools"``, the versions of the tools that made them (:func:`qaccel.toolchain.versions`).

    A renamed metric is written under its old name too (:data:`RENAMED_PREFIXES`).
    Raises ValueError naming any name not in :data:`METRICS`. Booleans are written
    as 0/1, None as null. Returns the object written.
    """
    unknown = sorted(set(values) - set(METRICS))
    if unknown:
        raise ValueError(f"unknown metric name(s) {', '.join(unknown)}: add them to qaccel.report.metrics.METRICS")
    out = {name: int(v) if isinstance(v, bool) else v for name, v in values.items()}
    out.update({old_name(name): out[name] for name in values if old_name(name)})
    out["units"] = {name: METRICS[name][0] for name in values}
    out["units"].update({old_name(name): METRICS[name][0] for name in values if old_name(name)})
    out["tools"] = toolchain.versions()
    Path(path).write_text(json.dumps(out, indent=1) + "\n")
    return out


def fpga_metric(device, what):
    """The metric name of ``what`` (lut, ff, bram, fmax) for ``device`` (e.g. ``"ice40-up5k"``)."""
    unit = "mhz" if what == "fmax" else "count"
    return f"fpga__{device.replace('-', '_')}__{what}__{unit}"


def metrics_from_synth(report):
    """The metrics of a :class:`qaccel.synth.SynthReport` (ASIC ones only if it has the ASIC part)."""
    m = {"qaccel__synth__seconds": report.seconds.total}
    if report.asic is not None:
        a, t = report.asic, report.timing
        m.update({
            "design__instance__count": a.total_cells,
            "design__instance__area": a.total_um2,
            "design__instance__count__class:sequential_cell": a.total_flip_flops,
            "design__instance__area__class:sequential_cell": a.sequential_um2,
            "synth__flip_flop__count": a.total_flip_flops,
            "qaccel__generic__cell__count": report.generic.total_cells,
            "qaccel__transistor__count": report.transistors.total,
            "qaccel__fanout_buffer__count": a.fanout_buffers.added,
            "qaccel__sta_netlist__area": a.flat_total_um2,
            "timing__setup__ws": t.slack_ns,
            "timing__setup__wns": t.wns_ns,
            "timing__setup__tns": t.tns_ns,
            "qaccel__sta__clock_period": t.clock_ns,
            "qaccel__fmax__mhz": t.fmax_mhz,
            "qaccel__critical_path__logic_levels": t.logic_levels,
            "qaccel__steps_per_cycle": STEPS_PER_CYCLE,
            "qaccel__steps_per_second": None if t.fmax_mhz is None else t.fmax_mhz * 1e6 * STEPS_PER_CYCLE,
        })
    for f in report.fpga:
        m.update({fpga_metric(f.device, "lut"): f.luts_design, fpga_metric(f.device, "ff"): f.ffs_design,
                  fpga_metric(f.device, "bram"): f.brams, fpga_metric(f.device, "fmax"): f.fmax_mhz})
    mode = getattr(report, "ecc", "none")
    if mode != "none":
        m["qaccel__ecc__mode"] = ECC_MODES.index(mode)
    learner = report.design.component == "QLearner"
    m.update(cost_metrics(getattr(report, "ecc_costs", []), "qaccel__learn__ecc" if learner else "qaccel__ecc"))
    return m


#: Inference figures of :func:`metrics_from_synth` that do not describe the learner (its steps per
#: cycle depend on the run: docs/spec.md section 9.6).
_INFERENCE_ONLY = ("qaccel__steps_per_cycle", "qaccel__steps_per_second")


def metrics_from_learner_synth(report):
    """The metrics of the learner's :class:`qaccel.synth.SynthReport` (``qaccel synth --learn``, the
    flow's ``synth_learn/``): those of :func:`metrics_from_synth` without the inference accelerator's
    steps per cycle, plus ``qaccel__learn__fmax__mhz``. Its updates per cycle depend on the run and
    are measured by ``qaccel flow``."""
    m = {k: v for k, v in metrics_from_synth(report).items() if k not in _INFERENCE_ONLY}
    if report.timing is not None:
        m["qaccel__learn__fmax__mhz"] = report.timing.fmax_mhz
    return m


def metrics_from_conveyor_synth(report, view, table_bits, cycles_per_step):
    """The metrics of the conveyor accelerator's :class:`qaccel.synth.SynthReport` (``qaccel conveyor
    --synth``): those of :func:`metrics_from_learner_synth` but its ``qaccel__learn__fmax__mhz``, plus the
    ``qaccel__conveyor__`` figures; ``view`` the design's V, ``table_bits`` its tables' bits,
    ``cycles_per_step`` its cycles a step."""
    m = {k: v for k, v in metrics_from_learner_synth(report).items() if k != "qaccel__learn__fmax__mhz"}
    fmax = None if report.timing is None else report.timing.fmax_mhz
    m.update({"qaccel__conveyor__fmax__mhz": fmax, "qaccel__conveyor__view": view,
              "qaccel__conveyor__table__bits": table_bits, "qaccel__conveyor__cycles_per_step": cycles_per_step,
              "qaccel__conveyor__steps_per_second": None if fmax is None else fmax * 1e6 / cycles_per_step})
    if report.asic is not None:
        m["qaccel__conveyor__instance__area"] = report.asic.total_um2
        m["qaccel__conveyor__flip_flop__count"] = report.asic.total_flip_flops
    return m


def study_metrics(study):
    """The metrics of a study's JSON object (:mod:`qaccel.runs.study`, what ``qaccel study`` writes
    to ``study.json``): its settings and, for point ``i`` of ``study["points"]``, its x (and density)
    and the mean, min, max and converged seeds of each measure. Raises ValueError past
    :data:`STUDY_POINTS` points."""
    points = study["points"]
    if len(points) > STUDY_POINTS:
        raise ValueError(f"{len(points)} study points: metrics.json names at most {STUDY_POINTS}")
    m = {"qaccel__study__points": len(points), "qaccel__study__seeds": len(study["seeds"]),
         "qaccel__study__episodes": study["episodes"], "qaccel__study__every": study["every"],
         "qaccel__study__optimal": study["optimal"], "qaccel__study__q_tol": study["q_tol"]}
    for i, p in enumerate(points):
        m[f"qaccel__study__point__{i}__x"] = p["x"]
        if "density" in p:
            m[f"qaccel__study__point__{i}__density"] = p["density"]
        for measure in ("policy", "value"):
            s = p[measure]
            for stat in ("mean", "min", "max"):
                m[f"qaccel__study__point__{i}__{measure}__episodes__{stat}"] = s[stat]
            m[f"qaccel__study__point__{i}__{measure}__reached"] = s["reached"]
    return m
