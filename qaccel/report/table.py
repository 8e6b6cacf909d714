"""Episode records (:class:`qaccel.record.Record`) printed in the form of thesis Tables 3.2 and 3.3."""

TILE_NAMES = {"S": "Start (S)", "T": "Tile (T)", "O": "Obstacle (O)", "E": "End (E)"}


def format_records(records, limit=None):
    """The records as a Table 3.2-style text table (at most ``limit`` rows) and a summary line."""
    agents = any(r.agent for r in records)          # a two-agent run (docs/spec.md section 4.3)
    lines = [("Agent  " if agents else "") + f"{'Episode No.':<12}{'Last tile':<15}{'No. of steps':<14}Reward"]
    shown = records if limit is None else records[:limit]
    for r in shown:
        lines.append((f"{r.agent:<7}" if agents else "")
                     + f"{r.episode:<12}{TILE_NAMES[r.last_tile.name]:<15}{r.steps:<14}{r.reward}")
    if len(shown) < len(records):
        lines.append(f"... {len(records) - len(shown)} more episodes")
    lines.append(summary(records))
    return "\n".join(lines)


def summary(records):
    n = len(records)
    wins = sum(r.reward for r in records)
    mean_steps = sum(r.steps for r in records) / n if n else 0.0
    ends = {t: sum(r.last_tile.name == t for r in records) for t in "EOST"}
    return (f"success rate {wins / n:.4f} ({wins}/{n}), mean steps {mean_steps:.2f}, "
            f"goal {ends['E']}, obstacle {ends['O']}, step limit {ends['S'] + ends['T']}")
