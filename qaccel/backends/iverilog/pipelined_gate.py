"""The ``gate`` backend of the pipelined learner: the OSU018-mapped netlist of
:class:`gateware.learn.pipelined.PipelinedLearner` with the cell models under Icarus (docs/spec.md 9.9).

:func:`pipelined_netlist` synthesises the learner for a run (:func:`qaccel.synth.synthesize`, ASIC only,
module :data:`~qaccel.backends.iverilog.pipelined_learner.TOP` as ``qaccel synth --learn --learner
pipelined`` names it) and returns its flat netlist; :func:`learn_pipelined_gate` runs the RTL's testbench
(:func:`~qaccel.backends.iverilog.pipelined_learner.pipelined_testbench`, which drives ports only) on it
with ``+load``: a netlist has no initial values, so both memories (flip-flops in the ASIC netlist) are
written through ``env_wr``/``q_wr`` after reset, as the RTL testbench does with ``+load``.

A netlist serves every map and run of its sizes and build parameters. :func:`check_pipelined_netlist`
refuses one built otherwise (exit 2, naming ``--netlist``): its ports give the geometry, the widths and
the walls and exploring-starts forms; the build parameters without a port (the update pipeline's depth S,
random ties, SARSA, the single-port form) by the registers and blocks of the flat netlist that only
that form has (:data:`FORM_MARKERS`; Yosys keeps their names when it flattens the design).
"""

import re
import tempfile
from dataclasses import replace
from pathlib import Path

from gateware.learn.pipelined import check_lag, stages_for

from qaccel.backends.amaranth.pipelined_learner import build_pipelined, pipelined_walls
from qaccel.backends.iverilog.learner import TOP as CLASSIC_TOP
from qaccel.backends.iverilog.learner import run_testbench
from qaccel.backends.iverilog.pipelined_learner import (TB, TOP, input_widths, parse_pipelined_output,
                                                        pipelined_plusargs, write_pipelined_verilog)
from qaccel.errors import UserError
from qaccel.memmap import MemMap
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize
from qaccel.tiles import TILE_BITS, WALL_TILE_BITS
from qaccel.tools import require

#: The build parameters without a port: (the form, its option, a name of the flat netlist, whether the
#: name is there exactly with the form or exactly without it). Random ties: the tie-break blocks
#: (docs/spec.md 11.3); SARSA: no ``cfg_lagged`` register (the form is exact only and holds ``lagged``
#: at 0, 9.9, so Yosys removes it); the single-port form: the Q table's memory ``q_ram.spram`` (9.9).
FORM_MARKERS = (("random ties", "--ties random", "tie_break.", True),
                ("SARSA", "--algo sarsa", "cfg_lagged", False),
                ("the single-port form", "--single-port", "q_ram.spram", True))

#: How a netlist for a run is made (the refusals' hint).
SYNTH_HINT = ("give no --netlist: the gate backend synthesises this run's design; or one of `qaccel synth --learn "
              "--learner pipelined` with this run's map size, --q-bits, --actions, counter widths, --lag, --ties, "
              "--starts and --wall-reward")

def pipelined_netlist(grid, cfg, workdir, lag=0, single_port=False, liberty=None):
    """Synthesise the pipelined learner of the run ``cfg`` with lag ``lag`` on ``grid`` (its sizes and build
    parameters; the single-port form with ``single_port``) into ``workdir`` and return its flat OSU018
    netlist, for :func:`learn_pipelined_gate`. ``liberty``: as for :func:`qaccel.synth.synthesize`."""
    check_lag(lag)
    design = build_pipelined(grid, replace(cfg, lag=lag), trace=False, single_port=single_port)
    return synthesize(design, TOP, workdir, liberty=liberty, generic_abc_script=FAST_GENERIC_ABC_SCRIPT).netlist


def _port_bits(text, port):
    """The width of input ``port`` of the netlist ``text``, or None without it."""
    m = re.search(rf"input\s+(?:signed\s+)?(?:\[(\d+):0\]\s+)?{re.escape(port)}\s*;", text)
    return None if m is None else (int(m.group(1)) + 1 if m.group(1) else 1)


def _has_name(text, name):
    """Whether the netlist ``text`` declares a wire whose (escaped) name starts with ``name``."""
    return re.search(rf"wire\s+(?:\[\d+:\d+\]\s+)?\\?{re.escape(name)}", text) is not None


def netlist_stages(text):
    """The update pipeline depth S of the pipelined learner's netlist ``text``: its last stage register
    ``pS_valid`` (0 when it has none)."""
    return max((int(s) for s in re.findall(r"wire\s+p(\d+)_valid\s*;", text)), default=0)


#: The module of each learner's netlist (``--learner``).
NETLIST_TOPS = {"classic": CLASSIC_TOP, "pipelined": TOP}


def check_netlist_module(netlist, learner):
    """The text of the flat netlist ``netlist``; :class:`~qaccel.errors.UserError` (naming ``--netlist``)
    if it cannot be read or has no module of ``learner``'s (:data:`NETLIST_TOPS`; naming the other
    learner when it is that one's)."""
    where = f"--netlist {netlist}"
    try:
        text = Path(netlist).read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{where}: cannot read the netlist ({getattr(err, 'strerror', None) or err})") from None
    tops = {name: re.search(rf"^\s*module\s+{top}\s*\(", text, re.M) is not None
            for name, top in NETLIST_TOPS.items()}
    if not tops[learner]:
        other = next((name for name, found in tops.items() if found), None)
        raise UserError(f"{where}: no module {NETLIST_TOPS[learner]}, the {learner} learner's"
                        + (f"; it is the {other} learner's ({NETLIST_TOPS[other]}): give --learner {other}, or a "
                           f"netlist of the {learner} learner" if other else
                           "; give the flat netlist (asic_flat.v) of `qaccel synth --learn`")
                        + " (or no --netlist: the gate backend synthesises one)")
    return text


def check_pipelined_netlist(netlist, grid, cfg, lag, single_port=False):
    """Refuse (:class:`~qaccel.errors.UserError` naming ``--netlist``) a ``netlist`` that is not the
    pipelined learner built for the run ``cfg`` with lag ``lag`` on ``grid``: its module, its ports' widths,
    the walls form (``r_wall``) and exploring starts (``random_starts``), the depth S (:func:`stages_for`
    ``lag``) and the :data:`FORM_MARKERS` forms (random ties, SARSA, ``single_port``)."""
    where, text = f"--netlist {netlist}", check_netlist_module(netlist, "pipelined")
    mm = MemMap(grid.rows, grid.cols)
    walls = pipelined_walls(grid, cfg)
    wanted = {**input_widths(grid, cfg), "q_wr__addr": mm.addr_bits, "q_wr__data": cfg.q_bits * cfg.n_actions,
              "env_wr__data": WALL_TILE_BITS if walls else TILE_BITS}
    for port, flag, needed in (("r_wall", "the walls form: a map with walls or --reward-wall other than the step "
                                "reward", walls), ("random_starts", "--starts random", cfg.starts == "random")):
        if (_port_bits(text, port) is not None) != needed:
            raise UserError(f"{where}: " + (f"no port {port}; this run ({flag}) needs it" if needed else
                                            f"port {port}, which this run (without {flag}) does not drive")
                            + f" ({SYNTH_HINT})")
    for port, bits in wanted.items():
        got = _port_bits(text, port)
        if got != bits:
            found = "no such port" if got is None else f"{got} bits"
            raise UserError(f"{where}: port {port} is {found}; this run needs {bits} bits ({SYNTH_HINT})")
    stages, need = netlist_stages(text), stages_for(lag)
    if stages != need:
        raise UserError(f"{where}: " + (f"its update pipeline has {stages} stages (p{stages}_valid)" if stages else
                                        "no update pipeline registers p1_valid ..; not a flat netlist of "
                                        "qaccel's synthesis")
                        + f"; --lag {lag} runs on the {need}-stage design ({SYNTH_HINT})")
    chosen = {"random ties": cfg.ties == "random", "SARSA": cfg.algo == "sarsa",
              "the single-port form": bool(single_port)}
    for form, flag, marker, with_form in FORM_MARKERS:
        if (_has_name(text, marker) == with_form) != chosen[form]:
            raise UserError(f"{where}: " + (f"built without {form}; this run ({flag}) needs it" if chosen[form] else
                                            f"built with {form}, which this run (without {flag}) does not use")
                            + f" ({SYNTH_HINT})")


def learn_pipelined_gate(grid, cfg, q_init=None, lag=0, netlist=None, workdir=None, single_port=False):
    """The pipelined learner's OSU018 netlist ``netlist`` (:func:`pipelined_netlist` of this run; checked by
    :func:`check_pipelined_netlist`) under Icarus with the cell models, run ``cfg`` with lag ``lag``
    (0, 3 or 5): ``(LearnResult, cycles)``. The testbench resets it and loads the map and the Q rows
    (``q_init``, default zero) through the host ports. ``workdir`` keeps the files (default: a temporary
    folder); ``single_port``: the netlist is the single-port form."""
    if netlist is None:
        raise UserError("the gate learning backend needs the pipelined learner's netlist (the gate backend "
                        "synthesises one when none is given; pipelined_netlist does it explicitly)")
    check_lag(lag)
    cfg = replace(cfg, lag=lag)
    check_pipelined_netlist(netlist, grid, cfg, lag, single_port)
    cells = require("osu018-verilog")
    with tempfile.TemporaryDirectory(prefix="qaccel-plearn-gate-") as tmp:
        work = Path(workdir or tmp)
        paths = write_pipelined_verilog(grid, cfg, work, q_init, design=False)
        out = run_testbench([paths["tb"].name, str(Path(netlist).resolve()), cells], work,
                            pipelined_plusargs(grid, cfg, lag, load=True, single_port=single_port), "gate", tb=TB)
        return parse_pipelined_output(out, grid, cfg, "gate-level pipelined learner")
