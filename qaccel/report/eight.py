"""The eight-learner run of the flow (docs/spec.md section 9.7) in ``report.json``, ``report.md``,
the flow's summary and ``metrics.json``: :class:`EightLearners`, :func:`eight_markdown`,
:func:`eight_summary`, :func:`eight_metrics` (filled by :func:`qaccel.flow.eight.eight_learners`)."""

from dataclasses import dataclass

from qaccel.backends.verilator.eight import TOP as EIGHT_TOP


@dataclass
class EightLearners:
    """The flow's eight-learner job (docs/spec.md section 9.7: ``runs`` runs over the eight
    learners) and its synthesis.

    ``seeds``, ``steps`` (one update each), ``success_during`` and ``greedy_success`` per run (the
    last: its final table's greedy policy, ``eval_episodes`` slippery episodes of the model, seed
    ``eval_seed``); ``cycles`` of the whole job; ``idle_cycles`` = cycles - sum(steps): the fill,
    the drains and the passes of learners with no run left; ``best`` the run with the highest
    greedy success, whose table ``best_policy`` (a :class:`qaccel.report.learn.PolicySuccess`) ran
    on the inference hardware."""

    episodes: int
    runs: int
    seeds: list
    backend: str
    equal_to_model: bool
    difference: str | None
    steps: list
    cycles: int
    idle_cycles: int
    updates_per_cycle: float
    seconds: float
    success_during: list
    eval_episodes: int
    eval_seed: int
    greedy_success: list
    best: int
    best_policy: object
    qtables: str
    fmax_mhz: float | None
    updates_per_second: float | None
    area_um2: float
    flip_flops: int
    critical_path: str
    logic_levels: int
    fpga: list


def _mhz(x):
    return "n/a" if x is None else f"{x:.1f}"


def eight_markdown(e, one_fmax_mhz=None, one_cycles=None, one_steps=None):
    """Markdown lines of the eight-learner subsection; the ``one_*`` figures are the one-learner run's."""
    ups = None if e.updates_per_second is None else e.updates_per_second / 1e6
    out = ["### Eight learners on one pipelined datapath (docs/spec.md section 9.7)", "",
           f"The one learner's clock is set by one whole step (the update feeds the next choice at every wall "
           f"bump). `EightLearners` (`gateware/learn/eight.py`, `{EIGHT_TOP}`) cuts that step into "
           f"eight pipeline stages and runs **eight independent learners** (Q-learning or SARSA) through them in a ring: each takes "
           f"a step every eighth cycle, the eight together one exact update per cycle; a learner's update is "
           f"written in its pass's last cycle and its next pass reads the table in the cycle after, so nothing "
           f"is forwarded and nothing stalls.", "",
           "Each learner is a section 9 run with its own seed and its own Q bank; a learner whose run is over "
           "drains its bank (one pass per cell, the table leaves through the `tables` stream) and takes the next "
           "waiting run, so that the ring stays busy while the runs differ in length.", "",
           f"Job: **{e.runs} runs** of {e.episodes:,} slippery episodes each (the thesis training run, Table 3.4, "
           f"run j seeded agent_seed({e.seeds[0]}, j)), on the {e.backend} backend: records and Q-tables of all "
           f"{e.runs} **" + ("equal to the model" if e.equal_to_model else f"NOT equal to the model: {e.difference}")
           + "**.", "",
           "| per run | min | median | max |", "|---|---|---|---|"]
    for name, values, fmt in (("steps (= updates)", e.steps, "{:,}"), ("success during learning", e.success_during, "{:.4f}"),
                              ("greedy success of its table (model)", e.greedy_success, "{:.4f}")):
        v = sorted(values)
        out.append(f"| {name} | {fmt.format(v[0])} | {fmt.format(v[len(v) // 2])} | {fmt.format(v[-1])} |")
    bp = e.best_policy
    out += ["", f"Greedy success: {e.eval_episodes:,} slippery episodes of the model (seed {e.eval_seed}); "
            f"the best table (run {e.best}, seed {e.seeds[e.best]}) on the inference hardware ({bp.backend}): "
            f"**{bp.hardware:.4f}** ({'equal to' if bp.equal_to_model else 'NOT equal to'} the model"
            + (f"; Gymnasium {bp.gymnasium:.4f}" if bp.gymnasium is not None else "") + ").", "",
            f"Throughput: {sum(e.steps):,} updates in {e.cycles:,} cycles = **{e.updates_per_cycle:.5f} updates "
            f"per cycle**. With Q-learning every pass of a run is a step with its update (no bubble); the "
            f"{e.idle_cycles:,} cycles without one are the ring's fill, the drains (a pass per cell after each run) and, at "
            f"the end, the passes of learners with no run left while the last runs finish (the runs differ in "
            f"length: {min(e.steps):,} to {max(e.steps):,} steps). At the OpenSTA Fmax of "
            f"**{_mhz(e.fmax_mhz)} MHz** that is **{_mhz(ups)} M exact updates/s** (cycles of the bit-exact "
            f"simulation divided by Fmax).", ""]
    if one_fmax_mhz and one_cycles:
        t1 = one_cycles / (one_fmax_mhz * 1e6)
        t8 = e.cycles / (e.fmax_mhz * 1e6) if e.fmax_mhz else None
        out += [f"Latency against throughput: one table from the one learner takes {one_cycles:,} cycles at "
                f"{_mhz(one_fmax_mhz)} MHz = {t1 * 1e3:.2f} ms ({one_steps:,} updates); {e.runs} tables from this "
                f"top take {e.cycles:,} cycles at {_mhz(e.fmax_mhz)} MHz = "
                + (f"{t8 * 1e3:.2f} ms" if t8 else "n/a") + ". A single learner on the eight-stage ring would "
                "step only every eighth cycle: this top is for runs of several learners (seeds, a "
                "hyperparameter search, an ensemble), not for one table sooner.", ""]
    out += [f"Synthesis (`synth_eight/`, OSU018 cells, OpenSTA typical, no wires): {e.area_um2:,.0f} µm² "
            f"({e.area_um2 / 1e6:.3f} mm²), {e.flip_flops:,} flip-flops (eight Q banks of flip-flops and "
            f"multiplexers), critical path `{e.critical_path}`, {e.logic_levels} cell levels."]
    if e.fpga:
        out += ["", "| FPGA | LUTs | FFs | block RAMs | Fmax (nextpnr) |", "|---|---|---|---|---|"]
        out += [f"| {f['device']} | {f['luts']} | {f['ffs']} | {f['brams']} | {_mhz(f['fmax_mhz'])} |"
                for f in e.fpga]
    return out + [""]


def eight_summary(e):
    """The lines ``qaccel flow`` prints for the eight-learner run."""
    ups = None if e.updates_per_second is None else e.updates_per_second / 1e6
    return [f"    eight learners, {e.runs} runs of {e.episodes} slippery episodes on {e.backend}: "
            f"{'=' if e.equal_to_model else '!='} model; best table {e.best_policy.hardware:.4f} on hardware; "
            f"Fmax {_mhz(e.fmax_mhz)} MHz, {e.updates_per_cycle:.5f} updates/cycle, {_mhz(ups)} M updates/s"]


def eight_metrics(e):
    """``metrics.json`` figures of the eight-learner run (docs/metrics.md)."""
    return {"qaccel__eight__runs": e.runs, "qaccel__eight__fmax__mhz": e.fmax_mhz, "qaccel__eight__updates_per_cycle": e.updates_per_cycle,
            "qaccel__eight__updates_per_second": e.updates_per_second,
            "qaccel__eight__instance__area": e.area_um2, "qaccel__eight__flip_flop__count": e.flip_flops,
            "qaccel__eight__equal_to_model": e.equal_to_model and e.best_policy.equal_to_model,
            "qaccel__eight__verilator__seconds": e.seconds,
            "qaccel__eight__policy_success": e.best_policy.hardware}
