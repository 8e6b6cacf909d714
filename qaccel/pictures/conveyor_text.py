"""A greedy episode of the conveyor case as text (docs/spec.md section 13): a strip of small ASCII
frames side by side, for a README that cannot embed the GIF of build/.

One frame a move, the grid's rows top to bottom: ``.`` a free cell, ``#`` an obstacle, ``W`` the
worker, ``P`` the part, ``A`` the arm, ``*`` the arm on the part (the catch). An agent hides the
worker under it. Above each frame its caption (``move K``); frames are wrapped into bands of
``per_line`` frames, a blank line between bands.
"""

#: The characters of a frame's cells.
FREE, OBSTACLE, WORKER, PART, ARM, CAUGHT = ".", "#", "W", "P", "A", "*"
#: Spaces between two frames of a band.
GAP = 3
#: The legend line under a strip.
LEGEND = "(. free, # obstacle, W worker, P part, A arm, * caught)"


def text_frame(cfg, arm, part, worker):
    """The rows (strings of ``cfg.cols`` characters) of one frame; ``cfg`` a
    :class:`sw.conveyor.ConveyorConfig`, ``arm``, ``part``, ``worker`` (row, col) cells or None."""
    cells = [[OBSTACLE if (a, b) in cfg.obstacles else FREE for b in range(cfg.cols)] for a in range(cfg.rows)]
    for cell, ch in ((worker, WORKER), (part, PART), (arm, ARM)):
        if cell is not None:
            cells[cell[0]][cell[1]] = ch
    if arm is not None and arm == part:
        cells[arm[0]][arm[1]] = CAUGHT
    return ["".join(row) for row in cells]


def text_strip(cfg, states, per_line=6):
    """The frames of ``states`` (``(arm, part, worker, moves)`` tuples, as
    :func:`sw.conveyor_env.greedy_episode` returns) side by side, ``per_line`` a band; a string of lines
    without trailing spaces, ending in a newline."""
    if per_line < 1:
        raise ValueError(f"per_line {per_line}: expected at least 1")
    width = max([cfg.cols] + [len(f"move {s[3]}") for s in states])
    bands = []
    for start in range(0, len(states), per_line):
        band = states[start:start + per_line]
        frames = [[f"move {moves}"] + text_frame(cfg, arm, part, worker) for arm, part, worker, moves in band]
        lines = [(" " * GAP).join(f[i].ljust(width) for f in frames).rstrip() for i in range(cfg.rows + 1)]
        bands.append("\n".join(lines))
    return "\n\n".join(bands) + "\n"


def catch_text(cfg, states, outcome, title=None, per_line=6):
    """The text of one greedy episode: ``title`` (if any), a line saying where the worker stood and how
    the episode ended after how many moves, the strip (:func:`text_strip`) and :data:`LEGEND`."""
    worker, moves = states[0][2], states[-1][3]
    head = ([title] if title else []) + [f"worker at row {worker[0]}, column {worker[1]}: {outcome} after "
                                         f"{moves} move{'s' if moves != 1 else ''}", ""]
    return "\n".join(head) + "\n" + text_strip(cfg, states, per_line) + LEGEND + "\n"
