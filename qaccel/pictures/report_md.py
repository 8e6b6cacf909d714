"""The picture sections of the flow's ``report.md``, from a :class:`qaccel.pictures.flow_pictures.FlowPictures`.

Nothing heavy is imported here: :mod:`qaccel.report.flow` imports this module, and
the command line imports that one at start-up.
"""

#: File-name words of the two episodes drawn: ending on an obstacle, reaching the goal.
ENDS = {"O": "obstacle", "E": "goal"}


def _runs(p):
    """``(where, run)`` of every hardware run behind the pictures (each compared with the model)."""
    if p is None:
        return []
    runs = [(f"amaranth backend, pictures of the {h.table}", h) for h in (p.hardware, p.thesis_hardware) if h]
    if p.hazard is not None:
        runs.append(("amaranth learner, pictures of the wall bump", p.hazard))
    return runs


def picture_runs(p):
    """The number of hardware runs behind the pictures that were compared with the model."""
    return len(_runs(p))


def differences(p):
    """``(where, difference)`` of every picture run that disagreed with the model."""
    return [(where, r.difference) for where, r in _runs(p) if not r.equal_to_model]


def _count(n, word):
    return f"{n} {word}{'' if n == 1 else 's'}"


def _same(h):
    return "equal to the model's" if h.equal_to_model else f"NOT equal to the model's: {h.difference}"


def _hardware_lines(h, figs="3.11 and 3.12", waves="3.15-3.17"):
    run = h.run
    mode = "slippery" if run["slippery"] else "deterministic"
    out = [f"From the accelerator's per-step trace (`amaranth.sim`, the `trace` port: position, executed and "
           f"chosen action, tile), {run['episodes']:,} {mode} episodes, seed {run['seed']}; records and trace "
           f"{_same(h)}. The two episodes drawn (thesis Figs {figs}) are, among the first {h.pick_within}, the "
           "shortest of each ending with at least one slip; a slip is a diamond on the move made and a dashed "
           "arrow for the move chosen.", ""]
    for kind in ("O", "E"):
        e = h.paths.get(kind)
        if e is None:
            out += [f"No episode among the first {h.pick_within} ended on {'an obstacle' if kind == 'O' else 'the goal'}.", ""]
            continue
        out += [f"Episode {e.episode}: {'ends on an obstacle' if kind == 'O' else 'reaches the goal'} after "
                f"{e.steps} steps, {_count(len(e.slips), 'slip')}, {_count(len(e.bumps), 'bump')}.", "",
                f"![episode {e.episode}, {ENDS[kind]}]({e.path})", ""]
    v = h.visits
    if v is not None:
        out += [f"Visits over all {v.episodes:,} episodes ({v.steps:,} steps): the start of every episode and "
                "every position after a step.", "", f"![visits]({v.path})", ""]
    if h.waves:
        out += [f"The accelerator's signals over the last cycles of those two episodes (thesis Figs {waves}), "
                f"from the VCD of the same run (`{h.vcd}`, open it in GTKWave): the position register, the "
                "chosen and executed action, where the step lands and its tile, the step and episode counters, "
                "`ends` (the OR of the obstacle, goal and step-limit comparators: the end-of-episode decision) "
                "and the record stream's valid and ready.", ""]
        out += [f"![signals, {ENDS[k]}]({w.path})" for k, w in sorted(h.waves.items(), key=lambda kv: kv[0] != "O")]
        out.append("")
    return out


def table_markdown(p):
    """The pictures of the flow's table: its policy map, and it on the accelerator."""
    if p is None:
        return []
    return (["## Pictures: the table on the accelerator", "",
             "Policy map of the table (the greedy action of each cell as the policy memory holds it -- the "
             "row's argmax, lowest code on a tie; cells shaded by the row's maximum; ties outlined, with the "
             "other maximal actions as hollow arrows):", "", f"![policy map]({p.table.path})", ""]
            + _hardware_lines(p.hardware))


def thesis_markdown(p):
    """The pictures of the thesis Fig 3.9 table (none off thesis4x4)."""
    if p is None or p.thesis_table is None:
        return []
    return (["### The thesis Fig 3.9 table in pictures", "",
             "Its policy map (thesis Fig 3.9 as a picture):", "", f"![thesis Fig 3.9 policy map]({p.thesis_table.path})",
             ""] + _hardware_lines(p.thesis_hardware))


def learner_markdown(p):
    """The on-chip learner's pictures: the learned table's policy map and the wall-bump waveform."""
    if p is None or p.learned_table is None:
        return []
    out = ["### The on-chip learner in pictures", "",
           "The policy map of the table the chip learned (q / 2^F):", "",
           f"![learned policy map]({p.learned_table.path})", ""]
    h = p.hazard
    if h is None or h.wave is None:
        return out + [f"No wall bump with a changed entry in the {h.episodes}-episode run drawn.", ""]
    return out + [
        f"A wall bump on the chip: a {h.episodes}-episode learning run on from that table (`amaranth.sim`, "
        f"records and table {_same(h)}; VCD `{h.vcd}`). In cycle {h.cycle} the agent at {h.position} bumps into "
        "the wall, so the next step reads the row this step updates (s' = s). The now lane writes the update "
        f"in the step's own cycle ({h.old / 2 ** h.frac_bits:.5f} -> {h.new / 2 ** h.frac_bits:.5f}), and in "
        f"cycle {h.cycle + 1} the row read returns the new value to the next choice: the hazard forwarded, "
        "without a stall (docs/spec.md section 9.6).", "", f"![wall bump]({h.wave.path})", ""]
