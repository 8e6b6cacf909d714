"""The conveyor case (a moving target) in fixed point: docs/spec.md section 13, written plainly.

Two tabular Q-learners step together on one grid: the *arm* (the pursuer) and the *part* (the
target), which moves toward a *worker* standing on a random cell each episode. It is the oracle a
later two-learner accelerator is compared against, as :mod:`sw.learn` is for one learner: the
update is :func:`qaccel.learnconfig.update_value`, the epsilon schedule
:func:`qaccel.learnconfig.next_epsilon`, the PRNG and the cell draw those of
:mod:`qaccel.prng` (sections 7, 9 and 11.2). Integer arithmetic only.

- :class:`ConveyorRewards` the rewards as reals; :class:`ConveyorConfig` a checked run in
  integers (build it with :meth:`ConveyorConfig.make`);
- :func:`transition` the deterministic core of one step (moves, tests, resets, rewards), shared
  with the float reference :mod:`sw.conveyor_env`;
- :func:`learn_conveyor` the run: per-episode :class:`EpisodeRecord` and the two integer tables.
"""

from dataclasses import dataclass, fields

import numpy as np

from qaccel.actions import action_set
from qaccel.errors import FieldError, UserError
from qaccel.learnconfig import DEFAULT_Q_BITS, LearnConfig, default_q_frac, next_epsilon, update_value
from qaccel.maps.grid import parse_text
from qaccel.prng import START_DRAWS, agent_seed, explores, random_action, start_cell, xorshift32
from qaccel.rewards import Rewards
from qaccel.tiles import Tile

from .learn import greedy_choice

#: The seed thesis's run (its appendix "Main Script"): a 10 x 10 grid, at most 100 moves, 200 episodes
#: (its Table 3), alpha 0.1 for the arm and 0.9 for the part, gamma 1.0, one epsilon for both that is
#: multiplied by 0.99 (floor 0.05) before every episode, starting from 1.0 (so 0.99 in the first).
SEED_ROWS = SEED_COLS = 10
SEED_MOVES = 100
SEED_EPISODES = 200
SEED_ALPHA_ARM, SEED_ALPHA_PART, SEED_GAMMA = 0.1, 0.9, 1.0
SEED_EPSILON_START, SEED_EPSILON_DECAY, SEED_EPSILON_MIN = 0.99, 0.99, 0.05
#: The seed draws the worker with ``np.random.randint(0, 9, 2)``: rows and columns 0..8 whatever the grid.
SEED_WORKER_SPAN = 9
#: The obstacle list the seed's Game_Matrix has commented out, as (row, column) cells (it is symmetric).
SEED_OBSTACLES = ((2, 2), (2, 7), (5, 5), (7, 2), (7, 7))
#: The seed's Table 3: (episodes, parts processed, success rate %), and its Pygame wall time in seconds.
SEED_TABLE3 = ((50, 42, 84), (100, 90, 90), (150, 139, 93), (200, 189, 95))
SEED_TABLE3_SECONDS = {50: 120, 100: 230, 150: 339, 200: 448}

#: Episode outcomes (docs/spec.md section 13.4).
CAUGHT, REACHED, OUT_OF_MOVES = "caught", "reached", "out of moves"
OUTCOMES = (CAUGHT, REACHED, OUT_OF_MOVES)
#: Action deltas (d_row, d_col) of the 4-action codes of docs/spec.md section 3: left, right, up, down.
DELTAS = action_set(4).deltas


@dataclass(frozen=True)
class ConveyorRewards:
    """The rewards of docs/spec.md section 13.3, as reals (the seed's by default).

    ``step`` each agent, each move; ``catch`` the arm when it lands on the part; ``caught`` the part
    then; ``reach`` the part when it lands on the worker; ``obstacle`` an agent landing on an obstacle.
    """

    step: float = -1
    catch: float = 50
    caught: float = -20
    reach: float = 50
    obstacle: float = -20

    def __post_init__(self):
        for f in fields(self):  # finite numbers, checked by Rewards (naming rewards.<field>)
            v = getattr(self, f.name)
            try:
                Rewards(step=v)
            except FieldError:
                raise FieldError(f"rewards.{f.name}", v, "a finite number") from None

    def arm(self):
        """The arm's rewards as a :class:`~qaccel.rewards.Rewards`: R_T step, R_O obstacle, R_E catch,
        R_W step (the arm has no losing reward)."""
        return Rewards(step=self.step, obstacle=self.obstacle, goal=self.catch, wall=self.step)

    def part(self):
        """The part's: R_T step, R_O obstacle, R_E reach, R_W caught (docs/spec.md section 13.3)."""
        return Rewards(step=self.step, obstacle=self.obstacle, goal=self.reach, wall=self.caught)


def _is_int(v):
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def parse_obstacles(text, name="obstacles"):
    """``(rows, cols, obstacles)`` of a map string (docs/spec.md section 2 letters): ``O`` (or ``H``)
    an obstacle, ``S``/``T``/``F`` free; ``E`` and ``W`` have no meaning here (exit 2)."""
    tiles = parse_text(text, name)
    bad = [(int(a), int(b)) for a, b in zip(*np.nonzero((tiles == Tile.E) | (tiles == Tile.W)))]
    if bad:
        a, b = bad[0]
        raise UserError(f"{name}: cell ({a},{b}) is {Tile(int(tiles[a, b])).name}; expected O (obstacle) or "
                        f"S/T/F (free): the conveyor case has no goal tile or walls (docs/spec.md section 13.1)")
    obstacles = tuple((int(a), int(b)) for a, b in zip(*np.nonzero(tiles == Tile.O)))
    return tiles.shape[0], tiles.shape[1], obstacles


@dataclass(frozen=True, kw_only=True)
class ConveyorConfig:
    """One conveyor run in integers (docs/spec.md section 13).

    ``rows``, ``cols`` the grid (2..256 rows, 1..256 columns); ``obstacles`` (row, col) cells;
    ``worker_rows``, ``worker_cols`` the box the worker is drawn in (rows 0..worker_rows-1, ...);
    ``view`` V, each offset component clamped to -V..V (None: the grid's own bound, the seed);
    ``max_moves`` the move budget; ``arm``, ``part`` each learner's
    :class:`~qaccel.learnconfig.LearnConfig` (episodes, W, F, alpha_q, gamma_q, the epsilon schedule,
    the rewards R_T/R_O/R_E/R_W of :meth:`ConveyorRewards.arm` / :meth:`ConveyorRewards.part`, its PRNG
    seed). The run's numbers are the arm's (``episodes``, ``q_bits``, schedule, ``seed``); the part's
    must equal them but for alpha, gamma, rewards and its seed, which is ``agent_seed(seed, 1)``.
    Build one from reals with :meth:`make`.
    """

    rows: int = SEED_ROWS
    cols: int = SEED_COLS
    obstacles: tuple = ()
    worker_rows: int = None
    worker_cols: int = None
    view: int = None
    max_moves: int = SEED_MOVES
    arm: LearnConfig
    part: LearnConfig

    def __post_init__(self):
        def need(name, ok, expected):
            value = getattr(self, name)
            if not ok(value):
                raise FieldError(name, value, expected)

        need("rows", lambda v: _is_int(v) and 2 <= v <= 256,
             "an integer 2..256 (the part starts in row 0 and the arm in the last row: they need two rows)")
        need("cols", lambda v: _is_int(v) and 1 <= v <= 256, "an integer 1..256")
        for name, side, dim in (("worker_rows", self.rows, "rows"), ("worker_cols", self.cols, "cols")):
            if getattr(self, name) is None:
                object.__setattr__(self, name, min(SEED_WORKER_SPAN, side))
            need(name, lambda v: _is_int(v) and 1 <= v <= side, f"an integer 1..{side} (at most {dim})")
        need("view", lambda v: v is None or (_is_int(v) and v >= 1), "an integer >= 1 (or leave it out: the full offsets)")
        need("max_moves", lambda v: _is_int(v) and 1 <= v <= 2 ** 32 - 1, "an integer 1..4294967295")
        cells = []
        for cell in self.obstacles:
            try:
                a, b = (int(c) for c in cell)
                ok = len(tuple(cell)) == 2 and 0 <= a < self.rows and 0 <= b < self.cols
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise FieldError("obstacles", cell, f"a cell (row, column) inside the {self.rows}x{self.cols} grid")
            cells.append((a, b))
        object.__setattr__(self, "obstacles", tuple(sorted(set(cells))))
        for who, cell in (("part", self.part_start), ("arm", self.arm_start)):
            if cell in self.obstacles:
                raise FieldError("obstacles", cell, f"no obstacle on the {who}'s start {cell} (docs/spec.md 13.1)")
        if not self.worker_cells():
            raise FieldError("worker_box", f"{self.worker_rows},{self.worker_cols}",
                             f"a worker box ({self.worker_rows}x{self.worker_cols} from the top-left corner) with "
                             f"a cell that is neither an obstacle nor a start (docs/spec.md 13.2)")
        for name in ("arm", "part"):
            need(name, lambda v: isinstance(v, LearnConfig) and v.algo == "q" and v.n_actions == 4
                 and not v.slippery and v.starts == "fixed" and v.ties == "lowest" and v.lag == 0,
                 "a LearnConfig of Q-learning, 4 actions, not slippery, fixed starts, lowest ties, lag 0")
        for name in ("episodes", "q_bits", "q_frac", "eps0", "eps_min", "decay_q"):
            if getattr(self.arm, name) != getattr(self.part, name):
                raise FieldError(f"part.{name}", getattr(self.part, name),
                                 f"{getattr(self.arm, name)}, the arm's (one schedule and one word for both)")
        if self.part.seed != agent_seed(self.arm.seed, 1):
            raise FieldError("part.seed", self.part.seed, f"agent_seed(arm.seed, 1) = {agent_seed(self.arm.seed, 1)}")

    # ------------------------------------------------------------------ derived numbers
    @property
    def episodes(self):
        return self.arm.episodes

    @property
    def seed(self):
        return self.arm.seed

    @property
    def part_start(self):
        """(row, col) where the part starts each episode and returns after an obstacle: (0, 0)."""
        return (0, 0)

    @property
    def arm_start(self):
        """The arm's: the bottom-left cell (rows - 1, 0) (the seed's (x, y) = (0, H - 1))."""
        return (self.rows - 1, 0)

    @property
    def bounds(self):
        """(Va, Vb): each offset's row component is clamped to -Va..Va, the column one to -Vb..Vb."""
        va, vb = self.rows - 1, self.cols - 1
        if self.view is not None:
            va, vb = min(va, self.view), min(vb, self.view)
        return va, vb

    @property
    def n_offsets(self):
        """How many offsets one relative position takes: (2 Va + 1)(2 Vb + 1); the arm's states."""
        va, vb = self.bounds
        return (2 * va + 1) * (2 * vb + 1)

    @property
    def arm_states(self):
        return self.n_offsets

    @property
    def part_states(self):
        return self.n_offsets ** 2

    def is_obstacle(self, cell):
        return cell in self.obstacles

    def worker_cells(self):
        """The cells the worker may stand on, in state order: in the box, not an obstacle, not a start."""
        banned = set(self.obstacles) | {self.part_start, self.arm_start}
        return [(a, b) for a in range(self.worker_rows) for b in range(self.worker_cols) if (a, b) not in banned]

    def offset_index(self, d_row, d_col):
        """The index of an offset (docs/spec.md 13.2): (clamp(d_row) + Va) * (2 Vb + 1) + clamp(d_col) + Vb."""
        va, vb = self.bounds
        d_row = -va if d_row < -va else va if d_row > va else d_row
        d_col = -vb if d_col < -vb else vb if d_col > vb else d_col
        return (d_row + va) * (2 * vb + 1) + d_col + vb

    def arm_state(self, arm, part):
        """The arm's state: the offset arm - part."""
        return self.offset_index(arm[0] - part[0], arm[1] - part[1])

    def part_state(self, part, arm, worker):
        """The part's state: offset(part - arm) * n_offsets + offset(part - worker)."""
        return (self.offset_index(part[0] - arm[0], part[1] - arm[1]) * self.n_offsets
                + self.offset_index(part[0] - worker[0], part[1] - worker[1]))

    # ------------------------------------------------------------------ from reals
    @classmethod
    def make(cls, episodes=SEED_EPISODES, rows=SEED_ROWS, cols=SEED_COLS, obstacles=(), worker_rows=None,
             worker_cols=None, view=None, max_moves=SEED_MOVES, alpha_arm=SEED_ALPHA_ARM,
             alpha_part=SEED_ALPHA_PART, gamma_arm=SEED_GAMMA, gamma_part=SEED_GAMMA,
             epsilon_start=SEED_EPSILON_START, epsilon_decay=SEED_EPSILON_DECAY, epsilon_min=SEED_EPSILON_MIN,
             rewards=None, q_bits=DEFAULT_Q_BITS, q_frac=None, seed=1):
        """Check the reals of a run and quantise them as :meth:`LearnConfig.make` does (docs/spec.md 9.1,
        13.5); ``rewards`` a :class:`ConveyorRewards` (None: the seed's); ``q_frac`` None: the largest F
        the rewards of both agents allow (:func:`~qaccel.learnconfig.default_q_frac`). A bad value is a
        :class:`~qaccel.errors.FieldError` naming the argument (``alpha_arm``, ``rewards.catch``, ...)."""
        rewards = ConveyorRewards() if rewards is None else rewards
        if not isinstance(rewards, ConveyorRewards):
            raise FieldError("rewards", rewards, "a ConveyorRewards")
        if not (_is_int(q_bits) and 2 <= q_bits <= 32):
            raise FieldError("q_bits", q_bits, "an integer 2..32")
        if q_frac is None:
            q_frac = min(default_q_frac(q_bits, rewards.arm()), default_q_frac(q_bits, rewards.part()))
        names = {"rewards.wall": "rewards.caught", "max_steps": "max_moves"}
        made = {}
        for who, alpha, gamma, r, goal in (("arm", alpha_arm, gamma_arm, rewards.arm(), "rewards.catch"),
                                           ("part", alpha_part, gamma_part, rewards.part(), "rewards.reach")):
            try:
                made[who] = LearnConfig.make(
                    episodes, max_moves, alpha=alpha, gamma=gamma,
                    epsilon_start=epsilon_start, epsilon_decay=epsilon_decay, epsilon_min=epsilon_min,
                    rewards=r, q_bits=q_bits, q_frac=q_frac,
                    seed=seed if who == "arm" else agent_seed(seed, 1))  # the arm's is checked first
            except FieldError as err:
                name = {**names, "rewards.goal": goal}.get(err.field, err.field)
                if name in ("alpha", "gamma"):
                    name = f"{name}_{who}"
                raise FieldError(name, err.value, err.expected) from None
        return cls(rows=rows, cols=cols, obstacles=tuple(obstacles), worker_rows=worker_rows,
                   worker_cols=worker_cols, view=view, max_moves=max_moves, arm=made["arm"], part=made["part"])


# ---------------------------------------------------------------------- one step


def moved(cfg, cell, action):
    """``cell`` moved by ``action`` (docs/spec.md section 3 code), clipped to the grid (a bump stays)."""
    da, db = DELTAS[action]
    a, b = cell[0] + da, cell[1] + db
    return (min(max(a, 0), cfg.rows - 1), min(max(b, 0), cfg.cols - 1))


@dataclass(frozen=True)
class Transition:
    """What one step does (docs/spec.md 13.3): the positions after it (resets applied), which tests
    held, which agent landed on an obstacle, and each agent's reward kind (``step``, ``catch``,
    ``caught``, ``reach`` or ``obstacle``: a :class:`ConveyorRewards` field name)."""

    arm: tuple
    part: tuple
    caught: bool
    reached: bool
    arm_hit: bool
    part_hit: bool
    arm_reward: str
    part_reward: str

    @property
    def ends(self):
        """True when the step ends the episode by a catch or a reach (the move budget aside)."""
        return self.caught or self.reached


def transition(cfg, arm, part, worker, arm_action, part_action):
    """The deterministic core of a step (docs/spec.md 13.3), positions as (row, col): both move,
    clipped to the grid; the reach test (part on the worker); the catch test (arm on the part);
    then an agent on an obstacle is sent back to its start. Returns a :class:`Transition`."""
    arm, part = moved(cfg, arm, arm_action), moved(cfg, part, part_action)
    reached = part == worker
    caught = arm == part
    arm_reward, part_reward = "step", "step"
    if reached:
        part_reward = "reach"
    if caught:
        arm_reward, part_reward = "catch", "caught"
    arm_hit, part_hit = cfg.is_obstacle(arm), cfg.is_obstacle(part)
    if arm_hit:
        arm_reward, arm = "obstacle", cfg.arm_start
    if part_hit:
        part_reward, part = "obstacle", cfg.part_start
    return Transition(arm, part, caught, reached, arm_hit, part_hit, arm_reward, part_reward)


def draw_worker(x, cfg):
    """``(x, cell, draws)``: the worker's cell drawn from PRNG state ``x`` (docs/spec.md 13.2, the rule
    of section 11.2 in the worker box): the PRNG advances, the cell is
    :func:`~qaccel.prng.start_cell` (r, worker_rows, worker_cols); a cell not allowed is drawn again, at
    most 16 draws, then the first allowed cell in state order stands in."""
    allowed = cfg.worker_cells()
    ok = set(allowed)
    for draw in range(1, START_DRAWS + 1):
        x = xorshift32(x)
        cell = start_cell(x, cfg.worker_rows, cfg.worker_cols)
        if cell in ok:
            return x, cell, draw
    return x, allowed[0], START_DRAWS


# ---------------------------------------------------------------------- the run


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode: ``episode`` (from 0), ``outcome`` (:data:`OUTCOMES`), ``moves`` taken, ``worker``
    its cell, ``arm_return`` / ``part_return`` the sums of each agent's integer rewards (at F)."""

    episode: int
    outcome: str
    moves: int
    worker: tuple
    arm_return: int
    part_return: int


@dataclass(frozen=True)
class ConveyorStep:
    """One step of a trace: ``episode``, ``move`` (1-based), the chosen actions, the
    :class:`Transition`, and the two updates as (state, action, new value)."""

    episode: int
    move: int
    arm_action: int
    part_action: int
    step: Transition
    arm_update: tuple
    part_update: tuple


@dataclass
class ConveyorResult:
    """A run: ``records`` one :class:`EpisodeRecord` per episode; ``q_arm`` (arm_states, 4) and ``q_part``
    (part_states, 4) the final tables, int64 at F; ``saturated`` True if any update clamped; ``steps``."""

    records: list
    q_arm: np.ndarray
    q_part: np.ndarray
    saturated: bool
    steps: int

    def success(self):
        """The cumulative success rate after each episode: catches so far / episodes so far (Table 3)."""
        caught = np.cumsum([r.outcome == CAUGHT for r in self.records])
        return caught / np.arange(1, len(self.records) + 1)


def _choose(x, e, row):
    """The action of docs/spec.md 9.2 step 1 for draw ``x``, threshold ``e`` and Q row ``row``."""
    return random_action(x, 4) if explores(x, e) else greedy_choice(row, x)


def learn_conveyor(cfg, trace=None):
    """Run ``cfg`` (a :class:`ConveyorConfig`) as docs/spec.md section 13 says; if ``trace`` is a list,
    one :class:`ConveyorStep` per step is appended. Returns a :class:`ConveyorResult`."""
    qa = [[0] * 4 for _ in range(cfg.arm_states)]
    qp = [[0] * 4 for _ in range(cfg.part_states)]
    reward = {who: {"step": c.r_step, "obstacle": c.r_obstacle, "catch": c.r_goal, "reach": c.r_goal,
                    "caught": c.r_wall} for who, c in (("arm", cfg.arm), ("part", cfg.part))}
    xa, xp = cfg.arm.seed, cfg.part.seed
    e = cfg.arm.eps0
    records, saturated, n_steps = [], False, 0

    def apply(q, s, c, rho, m, lc):
        nonlocal saturated
        new, clamped = update_value(q[s][c], rho, m, lc)
        q[s][c] = new
        saturated = saturated or clamped
        return (s, c, new)

    for episode in range(cfg.episodes):
        xa, worker, _ = draw_worker(xa, cfg)
        arm, part = cfg.arm_start, cfg.part_start
        moves = ret_a = ret_p = 0
        while True:
            xa, xp = xorshift32(xa), xorshift32(xp)
            sa, sp = cfg.arm_state(arm, part), cfg.part_state(part, arm, worker)
            ca, cp = _choose(xa, e, qa[sa]), _choose(xp, e, qp[sp])
            t = transition(cfg, arm, part, worker, ca, cp)
            moves += 1
            rho_a, rho_p = reward["arm"][t.arm_reward], reward["part"][t.part_reward]
            ret_a, ret_p = ret_a + rho_a, ret_p + rho_p
            arm, part = t.arm, t.part
            sa2, sp2 = cfg.arm_state(arm, part), cfg.part_state(part, arm, worker)
            ma = 0 if t.ends else max(qa[sa2])  # read before the update (sa2 may be sa)
            mp = 0 if t.ends else max(qp[sp2])
            ua = apply(qa, sa, ca, rho_a, ma, cfg.arm)
            up = apply(qp, sp, cp, rho_p, mp, cfg.part)
            if trace is not None:
                trace.append(ConveyorStep(episode, moves, ca, cp, t, ua, up))
            if t.ends or moves == cfg.max_moves:
                outcome = CAUGHT if t.caught else REACHED if t.reached else OUT_OF_MOVES
                records.append(EpisodeRecord(episode, outcome, moves, worker, ret_a, ret_p))
                e = next_epsilon(e, cfg.arm)
                break
        n_steps += moves
    return ConveyorResult(records, np.array(qa, dtype=np.int64), np.array(qp, dtype=np.int64).reshape(-1, 4),
                          saturated, n_steps)
