"""The ``iverilog`` and ``gate`` learning backends: the learner's generated Verilog, or its
OSU018-mapped netlist with the cell models, under Icarus Verilog.

:func:`write_learner_verilog` writes ``qlearner_top.v`` (Amaranth's Verilog
backend; memories initialised inline), ``env.hex`` and ``q.hex`` (the
environment and the starting Q rows in address order, for ``$readmemh``) and
the testbench ``tb_qlearner.v``. The testbench takes the run as plusargs
(``+episodes +max_steps +start_a +start_b +sarsa +alpha +gamma +eps0 +eps_min
+decay +r_step +r_obstacle +r_goal +seed +slippery +timeout``, and ``+r_wall`` and
``+random_starts`` when the learner has those inputs (docs/spec.md section 11; the start inputs are
then the fallback cell); the rewards as
signed decimals), with ``+load`` first writes both images through the host
write ports (a netlist has no initial values), and prints one ``RECORD
episode last_tile steps reward`` per record taken, ``CYCLES n`` (as in
:mod:`qaccel.backends.amaranth.learner`), ``SATURATED b``, then after ``done`` the
read-back, one ``Q addr row_hex`` and ``POLICY addr word_hex`` per address,
and ``END``.

Both backends return ``(LearnResult, cycles)`` like every learning backend
(:mod:`qaccel.runs.learning`).
"""

import re
import tempfile
from pathlib import Path

import numpy as np
from amaranth.back import verilog as amaranth_verilog

from gateware.learn.learner import QLearner
from sw.learn import LearnResult

from qaccel.errors import UserError
from qaccel.memmap import MemMap
from qaccel.backends.amaranth.learner import episode_draws, rows_in_address_order, section11_options, start_cell
from qaccel.pack import env_words
from qaccel.record import field_slices
from qaccel.backends.iverilog.inference import record_line
from qaccel.backends.verilog import ecc_testbench_parts, testbench_reset, testbench_run_loop
from qaccel.synth import FAST_GENERIC_ABC_SCRIPT, synthesize
from qaccel.tools import require, run_tool

TOP = "qlearner_top"
TB = "tb_qlearner"


def row_values(word, cfg):
    """The n_actions signed W-bit values of a Q row word (entry 0 in the low bits)."""
    w, values = cfg.q_bits, []
    for c in range(cfg.n_actions):
        v = (word >> (w * c)) & ((1 << w) - 1)
        values.append(v - (1 << w) if v >> (w - 1) else v)
    return values


def build_learner(grid, cfg, trace=False, q_init=None):
    """The learner for ``grid``'s geometry and ``cfg``'s widths, environment SRAM from the map."""
    return QLearner(grid.rows, grid.cols, cfg.n_actions, cfg.q_bits, episode_bits=cfg.episode_bits,
                    step_bits=cfg.step_bits, env_init=env_words(grid),
                    q_init=None if q_init is None else rows_in_address_order(grid, np.asarray(q_init)),
                    trace=trace, ecc=cfg.ecc, **section11_options(grid, cfg))


def _section11_parts(grid, cfg):
    """The testbench's lines for the section 11 inputs the learner of this run has (``r_wall``,
    ``random_starts``): (declarations, port connections, plusarg reads); empty without them."""
    opts = section11_options(grid, cfg)
    decl, ports, reads = "", "", ""
    if opts["wall_reward"]:
        decl += f"\n  reg signed [{cfg.q_bits - 1}:0] r_wall = 0;"
        ports += ", .r_wall(r_wall)"
        reads += '\n    if ($value$plusargs("r_wall=%d", v)) r_wall = v;'
    if opts["random_starts"]:
        decl += "\n  reg random_starts = 0;"
        ports += ", .random_starts(random_starts)"
        reads += '\n    if ($value$plusargs("random_starts=%d", v)) random_starts = v;'
    return decl, ports, reads


#: The testbench's ``+load``: ``env.hex`` and ``q.hex`` (into ``env_img``, ``q_img`` of ``DEPTH`` words)
#: written through the host write ports, one address a cycle (Verilog text, in the ``initial`` block).
LOAD_IMAGES = """    if ($test$plusargs("load")) begin
      $readmemh("env.hex", env_img);
      $readmemh("q.hex", q_img);
      for (i = 0; i < DEPTH; i = i + 1) begin
        @(negedge clk);
        env_wr__en = 1'b1; env_wr__addr = i; env_wr__data = env_img[i];
        q_wr__en = 1'b1; q_wr__addr = i; q_wr__data = q_img[i];
      end
      @(negedge clk);
      env_wr__en = 1'b0; q_wr__en = 1'b0;
    end
"""


def testbench(grid, cfg):
    """Verilog text of the learner's testbench for ``grid``'s geometry and ``cfg``'s widths."""
    mm = MemMap(grid.rows, grid.cols)
    w, n = cfg.q_bits, cfg.n_actions
    word = (n - 1).bit_length() + w
    f = field_slices(cfg.episode_bits, cfg.step_bits, ecc=cfg.ecc != "none")
    pw = sum(width for _, width in f.values())

    def sl(name):
        off, width = f[name]
        return f"results__payload[{off + width - 1}:{off}]"

    ecc_wires, ecc_ports, ecc_line, record_fmt, record_args = ecc_testbench_parts(cfg.ecc != "none", sl)
    extra_decl, extra_ports, extra_reads = _section11_parts(grid, cfg)
    tb = grid.tile_bits              # 3 with walls (docs/spec.md section 11.1)

    ints = ["episodes", "max_steps", "start_a", "start_b", "sarsa", "alpha", "gamma", "eps0", "eps_min",
            "decay", "seed", "slippery"]
    return f"""`timescale 1ns/1ps
// Testbench for {TOP}: generated by qaccel.backends.iverilog.learner (see its docstring for the plusargs).
module {TB};
  localparam DEPTH = {mm.depth};
  reg clk = 1'b0;
  reg rst = 1'b1;
  always #5 clk = ~clk;
  reg mode = 0, sarsa = 0, slippery = 0, start = 0, results__ready = 1;
  reg [{cfg.episode_bits - 1}:0] episodes = 1;
  reg [{cfg.step_bits - 1}:0] max_steps = 1;
  reg [{mm.row_bits - 1}:0] start_a = 0;
  reg [{mm.col_bits - 1}:0] start_b = 0;
  reg [15:0] alpha = 0, gamma = 0, eps0 = 0, eps_min = 0, decay = 0;
  reg signed [{w - 1}:0] r_step = 0, r_obstacle = 0, r_goal = 0;{extra_decl}
  reg [31:0] seed = 1;
  reg env_wr__en = 0, q_wr__en = 0;
  reg [{mm.addr_bits - 1}:0] env_wr__addr = 0, q_wr__addr = 0, q_rd__addr = 0, policy_rd__addr = 0;
  reg [{tb - 1}:0] env_wr__data = 0;
  reg [{n * w - 1}:0] q_wr__data = 0;
  wire busy, done, wr_ignored, saturated, results__valid;
  wire [{n * w - 1}:0] q_rd__data;
  wire [{word - 1}:0] policy_rd__data;
  wire [{pw - 1}:0] results__payload;{ecc_wires}

  {TOP} dut (
    .clk(clk), .rst(rst), .mode(mode), .sarsa(sarsa), .episodes(episodes), .max_steps(max_steps),
    .start_a(start_a), .start_b(start_b), .alpha(alpha), .gamma(gamma), .eps0(eps0), .eps_min(eps_min),
    .decay(decay), .r_step(r_step), .r_obstacle(r_obstacle), .r_goal(r_goal), .seed(seed),
    .slippery(slippery){extra_ports}, .start(start), .busy(busy), .done(done), .wr_ignored(wr_ignored),
    .saturated(saturated),
    .env_wr__en(env_wr__en), .env_wr__addr(env_wr__addr), .env_wr__data(env_wr__data),
    .q_wr__en(q_wr__en), .q_wr__addr(q_wr__addr), .q_wr__data(q_wr__data),
    .q_rd__en(1'b1), .q_rd__addr(q_rd__addr), .q_rd__data(q_rd__data),
    .policy_rd__en(1'b1), .policy_rd__addr(policy_rd__addr), .policy_rd__data(policy_rd__data),
    .results__valid(results__valid), .results__ready(results__ready), .results__payload(results__payload){ecc_ports}
  );

  reg [{tb - 1}:0] env_img [0:DEPTH-1];
  reg [{n * w - 1}:0] q_img [0:DEPTH-1];
  integer v, i;
  reg [63:0] cycle, timeout, v64;

  initial begin
{chr(10).join(f'    if ($value$plusargs("{p}=%d", v)) {p} = v;' for p in ints)}
    if ($value$plusargs("r_step=%d", v)) r_step = v;
    if ($value$plusargs("r_obstacle=%d", v)) r_obstacle = v;
    if ($value$plusargs("r_goal=%d", v)) r_goal = v;{extra_reads}
{testbench_reset()}{LOAD_IMAGES}""" + testbench_run_loop(ecc_line + """
        $display("CYCLES %0d", cycle);
        $display("SATURATED %0d", saturated);
        for (i = 0; i < DEPTH; i = i + 1) begin
          q_rd__addr = i; policy_rd__addr = i;
          #1 $display("Q %0d %h", i, q_rd__data);
          $display("POLICY %0d %h", i, policy_rd__data);
        end""", record_fmt, record_args)


def _hex(words, bits):
    digits = max(1, (bits + 3) // 4)
    return "".join(f"{w:0{digits}x}\n" for w in words)


def write_images(grid, cfg, outdir, q_init=None):
    """Write ``env.hex`` (the map) and ``q.hex`` (the ``q_init`` rows, default zero; ``cfg``'s widths)
    into ``outdir`` (made if missing), one word a line in address order; return their paths.
    OSError as raised."""
    out = Path(outdir)
    w, n = cfg.q_bits, cfg.n_actions
    rows = rows_in_address_order(grid, np.zeros((grid.n_states, n), dtype=np.int64) if q_init is None
                                 else np.asarray(q_init))
    packed = [sum((v & ((1 << w) - 1)) << (w * k) for k, v in enumerate(row)) for row in rows]
    paths = {"env": out / "env.hex", "q": out / "q.hex"}
    out.mkdir(parents=True, exist_ok=True)
    paths["env"].write_text(_hex(env_words(grid), grid.tile_bits))
    paths["q"].write_text(_hex(packed, n * w))
    return paths


def write_learner_verilog(grid, cfg, outdir, q_init=None, design=True):
    """Write ``qlearner_top.v`` (unless ``design`` is False), ``tb_qlearner.v``, ``env.hex`` and
    ``q.hex`` into ``outdir``; return a dict of their paths."""
    out = Path(outdir)
    try:
        paths = write_images(grid, cfg, out, q_init)
        paths["tb"] = out / f"{TB}.v"
        paths["tb"].write_text(testbench(grid, cfg))
        if design:
            paths["top"] = out / f"{TOP}.v"
            paths["top"].write_text(amaranth_verilog.convert(build_learner(grid, cfg, q_init=q_init), name=TOP,
                                                             emit_src=False))
    except OSError as err:
        raise UserError(f"output directory {outdir}: cannot write the learner's Verilog ({err.strerror})") from None
    return paths


def plusargs(grid, cfg, load=False):
    """The testbench's plusargs for the learning run ``cfg`` from ``grid``'s start."""
    (a, b), opts, draws = start_cell(grid, cfg), section11_options(grid, cfg), episode_draws(cfg)
    args = [f"+episodes={cfg.episodes}", f"+max_steps={cfg.max_steps}", f"+start_a={a}",
            f"+start_b={b}", f"+sarsa={int(cfg.algo == 'sarsa')}", f"+alpha={cfg.alpha_q}",
            f"+gamma={cfg.gamma_q}", f"+eps0={cfg.eps0}", f"+eps_min={cfg.eps_min}", f"+decay={cfg.decay_q}",
            f"+r_step={cfg.r_step}", f"+r_obstacle={cfg.r_obstacle}", f"+r_goal={cfg.r_goal}",
            f"+seed={cfg.seed}", f"+slippery={int(cfg.slippery)}",
            f"+timeout={cfg.episodes * (cfg.max_steps + 1 + draws) + MemMap(grid.rows, grid.cols).depth + 16}"]
    args += [f"+r_wall={cfg.r_wall}"] if opts["wall_reward"] else []
    args += ["+random_starts=1"] if opts["random_starts"] else []
    return args + (["+load"] if load else [])


def parse_output(text, grid, cfg, where, policy_of=None):
    """``(LearnResult, cycles)`` from the testbench's output; RuntimeError if it is incomplete.
    ``policy_of`` (a design without a policy memory, no ``POLICY`` lines): the policy words are
    ``policy_of(q)`` of the table read back."""
    mm = MemMap(grid.rows, grid.cols)
    n = cfg.n_actions
    records, cycles, saturated, rows, words, ecc = [], None, None, {}, {}, None
    for line in text.splitlines():
        parts = line.split()
        if parts[:1] == ["RECORD"]:
            records.append(record_line(parts, line, where, cfg.ecc != "none"))
        elif parts[:1] == ["ECC"]:
            ecc = {"mode": cfg.ecc, **dict(zip(("corrected", "detected", "error"), (int(x) for x in parts[1:4])))}
        elif parts[:1] == ["CYCLES"]:
            cycles = int(parts[1])
        elif parts[:1] == ["SATURATED"]:
            saturated = bool(int(parts[1]))
        elif parts[:1] == ["Q"]:
            rows[int(parts[1])] = int(parts[2], 16)
        elif parts[:1] == ["POLICY"]:
            words[int(parts[1])] = int(parts[2], 16)
        elif parts[:1] == ["TIMEOUT"]:
            raise RuntimeError(f"{where}: no done before the time-out ({len(records)} of {cfg.episodes} records)")
    if cycles is None or "END" not in text or len(rows) != mm.depth:
        raise RuntimeError(f"{where}: the testbench did not finish:\n{text[-2000:]}")
    q = np.zeros((grid.n_states, n), dtype=np.int64)
    policy = [0] * grid.n_states
    for a in range(grid.rows):
        for b in range(grid.cols):
            s, addr = grid.state(a, b), mm.address(a, b)
            q[s] = row_values(rows[addr], cfg)
            policy[s] = None if policy_of else words[addr]
    policy = policy_of(q) if policy_of else policy
    steps = sum(r.steps for r in records)
    return LearnResult(records, q, policy, saturated, steps, steps, ecc), cycles


def run_testbench(sources, workdir, args, name, tb=TB):
    """Compile ``sources`` (top module ``tb``) with Icarus in ``workdir`` and run it with ``args``: its output."""
    require("iverilog")
    require("vvp")
    run_tool(["iverilog", "-g2012", "-o", f"{name}.vvp", "-s", tb] + [str(s) for s in sources], workdir,
             log_path=Path(workdir) / f"{name}.compile.log")
    return run_tool(["vvp", "-n", f"{name}.vvp"] + args, workdir, log_path=Path(workdir) / f"{name}.run.log").output


def learn_iverilog(grid, cfg, q_init=None, workdir=None, load=False):
    """The learner's generated Verilog under Icarus: ``(LearnResult, cycles)``.
    ``load`` writes the images through the host ports first instead of using the inline init."""
    with tempfile.TemporaryDirectory(prefix="qaccel-learn-iverilog-") as tmp:
        work = Path(workdir or tmp)
        paths = write_learner_verilog(grid, cfg, work, q_init)
        out = run_testbench([paths["tb"].name, paths["top"].name], work, plusargs(grid, cfg, load), "rtl")
        return parse_output(out, grid, cfg, "iverilog learner")


def check_netlist_ports(netlist, grid, cfg):
    """Refuse a netlist whose ports do not fit ``grid``'s geometry, ``cfg``'s widths and the section 11
    inputs the run drives (``r_wall``, ``random_starts``: present exactly when the run has them)."""
    text = Path(netlist).read_text()
    mm = MemMap(grid.rows, grid.cols)
    opts = section11_options(grid, cfg)
    for port, flag, wanted in (("random_starts", "--starts random", opts["random_starts"]),
                               ("r_wall", "--reward-wall other than the step reward", opts["wall_reward"])):
        if bool(re.search(rf"input\s+(?:\[\d+:0\]\s+)?{port}\s*;", text)) != wanted:
            raise UserError(f"{netlist}: " + (f"no port {port}; this run ({flag}) needs it" if wanted else
                                              f"port {port}, which this run (without {flag}) does not drive")
                            + " (synthesise the learner for this run's section 11 options)")
    ports = [("episodes", cfg.episode_bits), ("max_steps", cfg.step_bits), ("r_step", cfg.q_bits),
             ("q_wr__addr", mm.addr_bits), ("q_wr__data", cfg.q_bits * cfg.n_actions),
             ("env_wr__data", grid.tile_bits)] + ([("r_wall", cfg.q_bits)] if opts["wall_reward"] else [])
    for port, bits in ports:
        m = re.search(rf"input\s+(?:signed\s+)?\[(\d+):0\]\s+{port}\s*;", text)
        if not m or int(m.group(1)) + 1 != bits:
            found = "no such port" if not m else f"{int(m.group(1)) + 1} bits"
            raise UserError(f"{netlist}: port {port} is {found}; this run needs {bits} bits "
                            f"(synthesise the learner for this map size, W, counter widths and walls)")


def learner_netlist(grid, cfg, workdir, liberty=None):
    """Synthesise the learner for ``grid``'s geometry and ``cfg``'s widths into ``workdir``
    (:func:`qaccel.synth.synthesize`, ASIC only) and return its flat OSU018 netlist, for
    :func:`learn_gate`. Takes minutes; one netlist serves every map and run of the same sizes."""
    return synthesize(build_learner(grid, cfg), TOP, workdir, liberty=liberty,
                      generic_abc_script=FAST_GENERIC_ABC_SCRIPT).netlist


def learn_gate(grid, cfg, q_init=None, netlist=None, workdir=None):
    """The learner's OSU018 netlist (``netlist``, a flat mapped netlist of :class:`QLearner` built for
    this geometry and these widths) under Icarus with the cell models: ``(LearnResult, cycles)``.
    The testbench resets it and loads the environment and the Q rows through the host ports."""
    if netlist is None:
        raise UserError("the gate learning backend needs the learner's netlist (qaccel.runs.learning.learn_on "
                        "synthesises one when none is given; learner_netlist does it explicitly)")
    cells = require("osu018-verilog")
    check_netlist_ports(netlist, grid, cfg)
    with tempfile.TemporaryDirectory(prefix="qaccel-learn-gate-") as tmp:
        work = Path(workdir or tmp)
        paths = write_learner_verilog(grid, cfg, work, q_init, design=False)
        out = run_testbench([paths["tb"].name, str(Path(netlist).resolve()), cells], work,
                            plusargs(grid, cfg, load=True), "gate")
        return parse_output(out, grid, cfg, "gate-level learner")
