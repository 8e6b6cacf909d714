"""The pipelined learner's cycle count (docs/spec.md 9.9), stepped cycle by cycle from the fixed-point
model's trace, for the tests of tests/gateware/test_pipelined_learner.py and
test_pipelined_walls_learner.py (with walls a move into ``W`` has one wall cycle first; with exploring
starts each episode's draws come first, :func:`episode_starts`), and :func:`check_run`, a run compared with
the model in every respect (the walls, ties and starts tests)."""

from gateware.learn.pipelined import stages_for
from qaccel.actions import action_set
from qaccel.backends.amaranth.pipelined_learner import learn_pipelined_amaranth
from qaccel.maps.starts import exploring_start
from qaccel.memmap import MemMap
from qaccel.prng import xorshift32
from qaccel.runs.learning import first_learn_difference
from qaccel.tiles import Tile
from sw.lagged import learn_lagged


def episode_starts(grid, cfg, trace):
    """``(starts, draws)``: each episode's start cell and, with ``cfg.starts`` "random", its number of
    draws (docs/spec.md 11.2), replayed from the seed: the PRNG draws an episode's start
    (:func:`~qaccel.maps.starts.exploring_start`), then advances once per step of the model's trace;
    ``draws`` is None for fixed starts."""
    episodes = cfg.episodes
    if cfg.starts == "fixed":
        return [grid.start] * episodes, None
    lengths = [0] * episodes
    for t in trace:
        lengths[t.episode] += 1
    x, starts, draws = cfg.seed, [], []
    for n in lengths:
        x, cell, k = exploring_start(x, grid)
        starts.append(cell)
        draws.append(k)
        for _ in range(n):
            x = xorshift32(x)
    return starts, draws


def targets(grid, cfg, trace, starts=None):
    """Per step of the model's trace: (cell the step was taken from, target of the executed move, the
    move went into a wall). The target is off the grid for an edge bump. ``starts``: each episode's
    start (default the map's)."""
    deltas = action_set(cfg.n_actions).deltas
    out, pos = [], grid.start
    for t in trace:
        if t.step == 1:
            pos = grid.start if starts is None else starts[t.episode]
        da, db = deltas[t.executed]
        target = (pos[0] + da, pos[1] + db)
        inside = 0 <= target[0] < grid.rows and 0 <= target[1] < grid.cols
        out.append((pos, target, inside and grid.tiles[target] == Tile.W))
        pos = (t.a, t.b)
    return out


def expected_cycles(grid, cfg, trace, lag, single_port=False):
    """(cycles, stalls) of a run with an always-ready consumer, from the model's trace: the pipeline
    of section 9.9 (P1 .. PS; the interlock in exact mode) stepped cycle by cycle, each episode's end
    decided in the cycle after its last step (two after it for a move into a wall: the wall cycle
    comes first), and at least two cycles after the last end. A wall cycle takes no step; P1 holds
    (lagged: every stage holds). ``single_port``: the cycle after a write (PS moving on while valid)
    is a port cycle: no step; lagged, nothing moves; exact, P1 moves only on a terminal tile or a bump.
    Exploring starts (``cfg.starts`` "random", :func:`episode_starts`): an episode's draws, one a cycle,
    from cycle 1 or its previous end's decision, the first one once P1 needs no row (exact: P1 empty or
    moving on; lagged: not in a port cycle unless terminal), no step taken; the first step is due in the
    cycle after the last draw. A draw cycle is not a stall; a cycle where the first draw waits is.
    SARSA (``cfg.algo`` "sarsa", exact; section 9.9 "SARSA"): a step's hazard skips P1 when P1's update is
    pending (neither terminal nor cut); P1 waits while a later stage holds its entry (s, c); a pending P1
    moves exactly with the next step; a cut one once its landing row is clean (bump or not)."""
    starts, draws = episode_starts(grid, cfg, trace)
    steps = []
    for t, (pos, _, wall) in zip(trace, targets(grid, cfg, trace, starts)):
        s, land = grid.state(*pos), grid.state(t.a, t.b)
        terminal = t.tile in (Tile.O, Tile.E)
        cut = not terminal and t.step == cfg.max_steps
        steps.append({"s": s, "land": land, "bump": land == s, "terminal": terminal, "wall": wall,
                      "ends": terminal or cut, "episode": t.episode, "c": t.chosen, "cut": cut,
                      "pending": cfg.algo == "sarsa" and not (terminal or cut)})
    assert steps[0]["s"] == grid.state(*starts[0])
    pipe = [None] * stages_for(lag)            # P1 .. PS
    i, cycle, stalls, flush_from, wall_cycle = 0, 1, 0, None, None
    undecided, last_taken, last_decision = False, None, -10
    row_ok = True                              # single port: no write in the last cycle
    drawing, left = draws is not None, draws[0] if draws else 0   # the draws of the next episode, left
    while True:
        if flush_from is not None and cycle >= flush_from and all(p is None for p in pipe):
            return cycle + 1, stalls
        in_wall = cycle == wall_cycle
        if undecided and not in_wall and cycle >= max(last_taken + 1, last_decision + 2):
            undecided, last_decision = False, cycle
            if i == len(steps):
                flush_from = cycle + 1
            elif draws is not None:
                drawing, left = True, draws[steps[i]["episode"]]
        flushing = flush_from is not None and cycle >= flush_from
        due = i < len(steps) and not undecided and not in_wall
        p1 = pipe[0]
        due = due and row_ok and not (drawing and left)
        clean = p1 is not None and row_ok and all(p is None or p["s"] != p1["land"] for p in pipe[1:])
        exact_go1 = p1 is not None and not in_wall and (p1["terminal"] or p1["bump"] or clean)
        row = steps[i]["s"] if i < len(steps) else None
        if cfg.algo == "sarsa":                # section 9.9, "SARSA"
            hazard = any(p is not None and p["s"] == row for p in pipe[1:]) or (
                p1 is not None and p1["s"] == row and not p1["pending"])
            same = p1 is not None and any(p is not None and (p["s"], p["c"]) == (p1["s"], p1["c"]) for p in pipe[1:])
            exact_go1 = p1 is not None and not in_wall and not same and (
                p1["terminal"] or (clean if p1["cut"] else due and not hazard))
        else:
            hazard = any(p is not None and p["s"] == row for p in pipe)
        # exploring starts: a draw is due; it is addressed once P1 needs no row
        draw = drawing and left and (p1 is None or (p1["terminal"] or row_ok if lag else exact_go1))
        if lag:
            take = due
            moves = take or (flushing and row_ok)
            go1 = moves and p1 is not None
        else:
            go1 = exact_go1
            take = due and not hazard and (p1 is None or go1)
            moves = True
        stalls += i < len(steps) and not take and not draw
        if draw:
            left -= 1
        elif drawing and not left:             # the start is known: the first step was due
            drawing = False
        row_ok = not (single_port and moves and pipe[-1] is not None)
        if moves:
            pipe = [None if go1 else p1, p1 if go1 else None] + pipe[1:-1]
        if take:
            pipe[0] = steps[i]
            undecided, last_taken = steps[i]["ends"], cycle
            wall_cycle = cycle + 1 if steps[i]["wall"] else None
            i += 1
        cycle += 1


def check_run(grid, cfg, lag, q_init=None, single_port=False, ready=None):
    """Run the model and the gateware (its single-port form with ``single_port``; the consumer
    ``ready``, default always ready); assert they agree in every respect -- results, writes in step
    order, the steps (a blocked move's trace cell is the wall's) -- and, with an always-ready consumer,
    the cycles follow :func:`expected_cycles`; return (hw result, model result, cycles, stalls, moves
    into a wall, the hardware's step cycles)."""
    want_trace, got_trace = [], []
    want = learn_lagged(grid, cfg, q_init, lag=lag, trace=want_trace)
    starts, _ = episode_starts(grid, cfg, want_trace)
    got, cycles = learn_pipelined_amaranth(grid, cfg, q_init, lag=lag, ready=ready, trace=got_trace,
                                           single_port=single_port)
    diff = first_learn_difference(got, want)
    assert diff is None, diff
    mm = MemMap(grid.rows, grid.cols)
    state = {mm.address(a, b): grid.state(a, b) for a in range(grid.rows) for b in range(grid.cols)}
    writes = [(state[c.write[0]], c.write[1], c.write[2]) for c in got_trace if c.write]
    assert writes == [u for t in want_trace for u in t.updates]
    moves = targets(grid, cfg, want_trace, starts)
    hw_steps = [(c.episode, c.step, c.a, c.b, c.chosen, c.executed) for c in got_trace if c.step]
    assert hw_steps == [(t.episode, t.step, *(target if wall else (t.a, t.b)), t.chosen, t.executed)
                        for t, (_, target, wall) in zip(want_trace, moves)]
    stalls = sum(c.stall for c in got_trace)
    if ready is None:
        assert (cycles, stalls) == expected_cycles(grid, cfg, want_trace, lag, single_port)
    return got, want, cycles, stalls, sum(wall for _, _, wall in moves), [c for c in got_trace if c.step]


def assert_same_run(got, cycles, want_run):
    """A backend's run (``got``, ``cycles``) equals ``want_run`` = (the model's result, the amaranth run's
    cycles): results by :func:`~qaccel.runs.learning.first_learn_difference`, and the cycle count."""
    want, want_cycles = want_run
    assert first_learn_difference(got, want) is None, first_learn_difference(got, want)
    assert cycles == want_cycles
