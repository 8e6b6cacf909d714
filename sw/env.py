"""A grid-world Gymnasium environment in the shape of FrozenLake (docs/spec.md sections 4 and 7).

:class:`GridWorld` turns a :class:`qaccel.maps.GridMap` into a Markov decision
process: a ``gymnasium.Env`` with ``Discrete`` observation and action spaces,
a transition table ``P[s][a]`` in exactly Gymnasium's format, and numpy arrays
of the same table for the compiled trainer (:mod:`sw.train`). Importing
:mod:`qaccel` registers it as ``qaccel/GridWorld-v0``::

    import gymnasium, qaccel
    env = gymnasium.make("qaccel/GridWorld-v0", map="thesis4x4", slippery=True)

Dynamics: the executed action is the chosen one, or when ``slippery`` its
counter-clockwise or clockwise neighbour (each 1/3, docs/spec.md section 7). A target
outside the grid, or on a wall ``W``, is blocked: the agent stays (a diagonal
bump is a bump as a whole; for 8 actions only the target cell counts,
docs/spec.md section 11.1), the step counts and the episode goes on. Landing
on ``O`` or ``E`` ends the episode (terminated); reaching ``max_steps`` steps
truncates it (the environment's own limit: it is registered without
Gymnasium's TimeLimit wrapper, so there is one truncation rule). The reward of
a transition depends on the tile it lands on, ``Rewards.wall`` for a blocked
move (:class:`~qaccel.rewards.Rewards`; by default ``wall`` is ``step``, the
old bump). ``reset(options={"start": (a, b)})`` starts the episode there,
``options={"starts": "random"}`` at a free cell drawn from ``np_random``
(docs/spec.md section 11.7).

Action codes are docs/spec.md section 3's, NOT FrozenLake's: with 4 actions
0 left, 1 right, 2 up, 3 down (FrozenLake: 0 left, 1 down, 2 right, 3 up;
:data:`qaccel.actions.GYM_TO_OURS` converts); with 8 actions clockwise from
left (0 left, 1 up-left, 2 up, ... 7 down-left).
"""

from functools import cached_property

import gymnasium
import numpy as np
from gymnasium import spaces

from qaccel.actions import action_set
from qaccel.errors import FieldError, UserError
from qaccel.maps import STARTS, GridMap, check_cell, load_map
from qaccel.rewards import INDOOR, PRESETS, THESIS, WAREHOUSE, Rewards
from qaccel.tiles import FREE, TERMINAL, Tile

__all__ = ["GridWorld", "Rewards", "PRESETS", "THESIS", "WAREHOUSE", "INDOOR", "default_max_steps"]

#: Tile colours of the ``rgb_array`` rendering (as :mod:`sw.plots`' map pictures), and the agent's.
TILE_RGB = np.array([(0x9e, 0xca, 0xe1), (0xf7, 0xfb, 0xff), (0x63, 0x63, 0x63), (0x74, 0xc4, 0x76),
                     (0x25, 0x25, 0x25)], dtype=np.uint8)  # indexed by Tile code: S, T, O, E, W
AGENT_RGB = np.array((0xd6, 0x27, 0x28), dtype=np.uint8)
GRID_RGB = np.array((0x99, 0x99, 0x99), dtype=np.uint8)


def default_max_steps(grid):
    """The step limit used when none is given: FrozenLake's 100 for up to 16 states,
    200 for up to 64 states (FrozenLake 8x8), else 4 * rows * cols."""
    n = grid.rows * grid.cols
    if n <= 16:
        return 100
    if n <= 64:
        return 200
    return 4 * n


class GridWorld(gymnasium.Env):
    """A grid world built from a map, as a Gymnasium environment.

    Parameters: ``grid`` a :class:`~qaccel.maps.GridMap` (or ``map``, a built-in
    map name or a map file, for ``gymnasium.make``; neither: ``thesis4x4``);
    ``n_actions`` 4 or 8; ``slippery`` the docs/spec.md section 7 slip;
    ``rewards`` a :class:`~qaccel.rewards.Rewards` or a preset name
    (``"thesis"``, ``"warehouse"``, ``"indoor"``); ``max_steps`` the step limit
    (None: :func:`default_max_steps`); ``seed`` seeds ``self.np_random``, the
    Generator slips and random starts are drawn from (``reset(seed=...)`` reseeds it,
    as any Gymnasium environment); ``render_mode`` None, ``"ansi"`` or ``"rgb_array"``.

    Spaces: observations are states ``s = a * cols + b`` (``Discrete(rows*cols)``),
    actions docs/spec.md section 3 codes (``Discrete(n_actions)``), not FrozenLake's.

    Members: ``P[s][a]`` a list of ``(prob, next_state, reward, terminated)``
    (Gymnasium's format: ``[(1.0, s, 0, True)]`` in a terminal state, three
    entries of 1/3 when slippery, listed separately even when they coincide);
    the arrays ``next_state[s, e]`` and ``reward[s, e]`` for the *executed*
    action ``e`` (a terminal ``s`` stays with reward 0), ``terminal[s]``, and
    ``slip[a, k]`` the executed action for slip draw k (0 chosen, 1 ccw, 2 cw;
    all three equal ``a`` when not slippery); ``start_state``; ``free_states`` the
    states of the free cells (``S``, ``T``) in order, where exploring starts draw; ``s`` the
    current state and ``elapsed`` the steps taken in this episode.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(self, grid=None, n_actions=4, slippery=False, rewards=THESIS, max_steps=None, seed=None,
                 *, map=None, render_mode=None):
        if grid is not None and map is not None:
            raise ValueError("GridWorld: give grid (a GridMap) or map (a name or file), not both")
        spec = grid if grid is not None else map if map is not None else "thesis4x4"
        self.grid = spec if isinstance(spec, GridMap) else load_map(spec)
        if isinstance(rewards, str):
            if rewards not in PRESETS:
                raise FieldError("rewards", rewards, f"a Rewards or a preset name ({', '.join(PRESETS)})")
            rewards = PRESETS[rewards]
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: expected None or one of "
                             f"{', '.join(self.metadata['render_modes'])}")
        grid = self.grid
        self.actions = action_set(n_actions)
        self.n_actions = self.actions.n
        self.n_states = grid.rows * grid.cols
        self.slippery = bool(slippery)
        self.rewards = rewards
        self.max_steps = default_max_steps(grid) if max_steps is None else int(max_steps)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(self.n_states)
        self.action_space = spaces.Discrete(self.n_actions)
        self.start_state = grid.state(*grid.start)
        self._build_arrays()
        self.last_action = None
        self.reset(seed=seed)

    def _build_arrays(self):
        """``terminal``, ``next_state``, ``reward`` and ``slip`` (see the class docstring), by numpy over
        all states at once: a 256 x 256 map takes milliseconds."""
        g, acts = self.grid, self.actions
        tiles = g.tiles.reshape(-1).astype(np.int64)
        states = np.arange(self.n_states, dtype=np.int64)
        self.terminal = np.isin(tiles, TERMINAL)
        self.free_states = states[np.isin(tiles, FREE)]  # the cells an exploring start may draw
        landed = np.array([self.rewards.of_tile(t) for t in range(len(Tile))], dtype=np.float64)
        aa, bb = np.divmod(states, g.cols)
        self.next_state = np.empty((self.n_states, self.n_actions), dtype=np.int64)
        self.reward = np.empty((self.n_states, self.n_actions), dtype=np.float64)
        for e, (da, db) in enumerate(acts.deltas):
            ta, tb = aa + da, bb + db
            inside = (ta >= 0) & (ta < g.rows) & (tb >= 0) & (tb < g.cols)
            target = np.where(inside, ta * g.cols + tb, states)
            moves = inside & (tiles[target] != Tile.W)  # else blocked: an edge (a bump, as a whole) or a wall
            s2 = np.where(moves, target, states)
            self.next_state[:, e] = np.where(self.terminal, states, s2)
            self.reward[:, e] = np.where(self.terminal, 0.0, np.where(moves, landed[tiles[s2]], self.rewards.wall))
        if self.slippery:
            self.slip = np.array([[c, acts.ccw(c), acts.cw(c)] for c in range(self.n_actions)], dtype=np.int64)
        else:
            self.slip = np.repeat(np.arange(self.n_actions, dtype=np.int64)[:, None], 3, axis=1)

    @cached_property
    def P(self):
        """Gymnasium's transition table ``P[s][a]``, built on first use (a large map's dict is big and
        the trainer does not need it)."""
        P = {}
        for s in range(self.n_states):
            P[s] = {}
            for a in range(self.n_actions):
                if self.terminal[s]:
                    P[s][a] = [(1.0, s, 0, True)]
                    continue
                executed = self.slip[a] if self.slippery else [a]
                prob = 1.0 / len(executed)
                P[s][a] = [(prob, int(self.next_state[s, e]), float(self.reward[s, e]),
                            bool(self.terminal[self.next_state[s, e]])) for e in executed]
        return P

    def reset(self, seed=None, options=None):
        """Start an episode; ``seed`` reseeds ``self.np_random`` (Gymnasium's seeding). Returns
        ``(obs, info)``.

        ``options`` None or a dict: ``{"start": (a, b)}`` starts at that cell (checked like
        ``--start``: inside the grid, on ``S`` or ``T``); ``{"starts": "random"}`` at a free cell
        drawn uniformly from ``self.np_random`` (``"fixed"``: the start state, the default). A bad
        cell, another value or another key raises ``ValueError``."""
        super().reset(seed=seed)
        self.s = self._start_of(options)
        self.elapsed = 0
        self.last_action = None
        return int(self.s), {"prob": 1.0}

    def _start_of(self, options):
        """The start state that ``reset(options=...)`` asks for (see :meth:`reset`)."""
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise ValueError(f"reset options {options!r}: expected a dict or None")
        unknown = sorted(set(options) - {"start", "starts"}, key=str)
        if unknown:
            raise ValueError(f"reset options: unknown key {unknown[0]!r}; expected 'start' or 'starts'")
        starts = options.get("starts", "fixed")
        if starts not in STARTS:
            raise ValueError(f"reset options: starts {starts!r}; expected one of {', '.join(STARTS)}")
        if "start" in options:
            if starts == "random":
                raise ValueError("reset options: 'start' and 'starts': 'random' together; give one of them")
            cell = options["start"]
            if (not isinstance(cell, (tuple, list)) or len(cell) != 2
                    or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in cell)):
                raise ValueError(f"reset options: start {cell!r}; expected (a, b), two integers (row, column)")
            try:
                a, b = check_cell(self.grid.tiles, tuple(cell), "reset options", "start")
            except UserError as err:
                raise ValueError(str(err)) from None
            return self.grid.state(a, b)
        if starts == "random":
            return int(self.free_states[self.np_random.integers(len(self.free_states))])
        return self.start_state

    def step(self, action):
        """Take ``action`` (a docs/spec.md section 3 action code). Returns
        ``(obs, reward, terminated, truncated, info)``; ``info["action"]`` is the executed
        action, ``info["prob"]`` the probability of this ``P`` entry (1/3 when slippery)."""
        if not 0 <= action < self.n_actions:
            raise ValueError(f"action {action}: expected 0..{self.n_actions - 1}")
        executed = int(self.slip[action, self.np_random.integers(3)]) if self.slippery else int(action)
        s = self.s
        s2 = int(self.next_state[s, executed])
        reward = 0.0 if self.terminal[s] else float(self.reward[s, executed])
        terminated = bool(self.terminal[s2])
        self.s = s2
        self.elapsed += 1
        self.last_action = executed
        truncated = not terminated and self.elapsed >= self.max_steps
        prob = 1.0 if self.terminal[s] or not self.slippery else 1.0 / 3.0  # len(self.P[s][action])
        return s2, reward, terminated, truncated, {"action": executed, "prob": prob}

    def render(self):
        """The current state as text (``"ansi"``: the tile letters, the agent's tile in brackets, the last
        executed action above) or as an image (``"rgb_array"``: ``(rows*cell, cols*cell, 3)`` uint8, tiles
        coloured, the agent a red disc). None, with a warning, when no ``render_mode`` was given."""
        if self.render_mode is None:
            gymnasium.logger.warn("GridWorld.render() without a render_mode; give render_mode='ansi' or "
                                  "'rgb_array' when making the environment")
            return None
        if self.render_mode == "ansi":
            return self._render_text()
        return self._render_rgb()

    def _render_text(self):
        g = self.grid
        agent = divmod(int(self.s), g.cols)
        lines = [] if self.last_action is None else [f"  ({self.actions.names[self.last_action]})"]
        for a, row in enumerate(g.letters()):
            lines.append("".join(f"[{ch}]" if (a, b) == agent else f" {ch} " for b, ch in enumerate(row)))
        return "\n".join(lines) + "\n"

    def _render_rgb(self):
        g = self.grid
        cell = max(8, min(64, 512 // max(g.rows, g.cols)))  # at most 512 pixels a side, at least 8 a cell
        img = TILE_RGB[g.tiles].repeat(cell, axis=0).repeat(cell, axis=1)
        img[::cell, :] = img[-1, :] = GRID_RGB  # cell borders
        img[:, ::cell] = img[:, -1] = GRID_RGB
        a, b = divmod(int(self.s), g.cols)
        yy, xx = np.ogrid[:cell, :cell]
        centre, radius = (cell - 1) / 2, 0.3 * cell
        disc = (yy - centre) ** 2 + (xx - centre) ** 2 <= radius ** 2
        img[a * cell:(a + 1) * cell, b * cell:(b + 1) * cell][disc] = AGENT_RGB
        return img
