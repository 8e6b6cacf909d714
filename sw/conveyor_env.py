"""The float reference of the conveyor case (docs/spec.md section 13): a two-agent ``gymnasium.Env``,
a numpy Q-learning trainer over it in the seed thesis's floats, pictures and an animated GIF.

- :class:`ConveyorEnv` steps the arm and the part together: the action is a pair (arm, part), the
  observation a dict of both states, the reward an array (arm, part). Its dynamics are
  :func:`sw.conveyor.transition`, the same integer core the fixed-point model uses, so the two
  differ only in the learning numbers (floats here) and the random draws (numpy's generator here,
  the section 7 PRNG there). ``render_mode="rgb_array"`` draws a frame with Pillow.
- :func:`train_conveyor` the seed's learners in float64: Q[s][a] += alpha (r + gamma max Q[s'] - Q[s][a]),
  one epsilon for both (0.99, 0.9801, ...: the seed's 1.0 decayed before every episode), explore when a
  uniform draw is at most epsilon; one :class:`sw.conveyor.EpisodeRecord` per episode and the two tables.
- :func:`success_curves` / :func:`curve_summary` the Table 3 curve over several seeds;
  :func:`greedy_episode`, :func:`greedy_frames` and :func:`write_gif` one
  greedy episode.
"""

from dataclasses import dataclass

import gymnasium
import numpy as np
from gymnasium import spaces
from PIL import Image, ImageDraw

from .conveyor import (SEED_ALPHA_ARM, SEED_ALPHA_PART, SEED_EPISODES, SEED_EPSILON_DECAY, SEED_EPSILON_MIN,
                       SEED_EPSILON_START, SEED_GAMMA)
from .conveyor import (CAUGHT, OUT_OF_MOVES, REACHED, SEED_TABLE3, ConveyorConfig, ConveyorRewards, EpisodeRecord,
                       transition)

#: Frame colours (RGB): background, grid lines, obstacle, worker, part, arm.
COLOURS = {"free": (247, 251, 255), "grid": (153, 153, 153), "obstacle": (99, 99, 99), "worker": (116, 196, 118),
           "part": (33, 113, 181), "arm": (214, 39, 40), "text": (20, 20, 20)}


class ConveyorEnv(gymnasium.Env):
    """The conveyor grid as a two-agent Gymnasium environment (docs/spec.md section 13).

    Parameters: ``cfg`` a :class:`sw.conveyor.ConveyorConfig` (grid, obstacles, worker box, view, move
    budget; None: the seed's); ``rewards`` a :class:`sw.conveyor.ConveyorRewards` in reals (None: the
    seed's); ``render_mode`` None or ``"rgb_array"``; ``cell`` the pixels of a cell side in a frame.

    Spaces: ``action_space`` ``MultiDiscrete([4, 4])``, (arm action, part action) in docs/spec.md
    section 3 codes; ``observation_space`` ``Dict(arm=Discrete(n), part=Discrete(n * n))``, the state
    indices of section 13.2. ``step`` returns ``(obs, rewards, terminated, truncated, info)`` with
    ``rewards`` a float64 array (arm, part); terminated on a catch or a reach, truncated when the move
    budget is spent; ``info`` has ``outcome`` (on the last step), ``arm``, ``part``, ``worker``.
    ``reset(options={"worker": (a, b)})`` puts the worker there instead of drawing it from
    ``np_random`` (uniform over :meth:`ConveyorConfig.worker_cells`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, cfg=None, rewards=None, render_mode=None, cell=32):
        self.cfg = ConveyorConfig.make() if cfg is None else cfg
        self.rewards = ConveyorRewards() if rewards is None else rewards
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode, self.cell = render_mode, int(cell)
        self.action_space = spaces.MultiDiscrete([4, 4])
        self.observation_space = spaces.Dict({"arm": spaces.Discrete(self.cfg.arm_states),
                                              "part": spaces.Discrete(self.cfg.part_states)})
        self.arm = self.part = self.worker = None
        self.moves, self.outcome = 0, None

    def _obs(self):
        c = self.cfg
        return {"arm": int(c.arm_state(self.arm, self.part)), "part": int(c.part_state(self.part, self.arm, self.worker))}

    def _info(self):
        info = {"arm": self.arm, "part": self.part, "worker": self.worker, "moves": self.moves}
        if self.outcome is not None:
            info["outcome"] = self.outcome
        return info

    def reset(self, *, seed=None, options=None):
        """Start an episode: the part at (0, 0), the arm at (rows - 1, 0), the worker drawn (or
        ``options["worker"]``). Returns ``(obs, info)``."""
        super().reset(seed=seed)
        cells = self.cfg.worker_cells()
        worker = (options or {}).get("worker")
        if worker is None:
            worker = cells[int(self.np_random.integers(len(cells)))]
        elif tuple(worker) not in cells:
            raise ValueError(f"worker {worker!r}: expected one of the allowed cells {cells}")
        self.worker = tuple(int(v) for v in worker)
        self.arm, self.part = self.cfg.arm_start, self.cfg.part_start
        self.moves, self.outcome = 0, None
        return self._obs(), self._info()

    def step(self, action):
        """One move of both agents: ``action`` = (arm action, part action)."""
        arm_action, part_action = (int(a) for a in action)
        t = transition(self.cfg, self.arm, self.part, self.worker, arm_action, part_action)
        self.arm, self.part = t.arm, t.part
        self.moves += 1
        r = self.rewards
        rewards = np.array([getattr(r, t.arm_reward), getattr(r, t.part_reward)], dtype=np.float64)
        truncated = not t.ends and self.moves >= self.cfg.max_moves
        if t.ends or truncated:
            self.outcome = CAUGHT if t.caught else REACHED if t.reached else OUT_OF_MOVES
        return self._obs(), rewards, bool(t.ends), bool(truncated), self._info()

    def render(self):
        """An RGB frame (uint8, H x W x 3) of the grid, or None without ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        return draw_frame(self.cfg, self.arm, self.part, self.worker, self.cell, self.outcome)


def draw_frame(cfg, arm, part, worker, cell=32, outcome=None, caption=None):
    """A frame of the grid as a uint8 array: obstacles grey, the worker a green square, the part a blue
    disc, the arm a red ring; ``caption`` (or the outcome) written in a strip underneath."""
    strip = 16
    img = Image.new("RGB", (cfg.cols * cell + 1, cfg.rows * cell + 1 + strip), COLOURS["free"])
    d = ImageDraw.Draw(img)

    def box(a, b, pad=0):
        return (b * cell + pad, a * cell + pad, (b + 1) * cell - pad, (a + 1) * cell - pad)

    for a, b in cfg.obstacles:
        d.rectangle(box(a, b), fill=COLOURS["obstacle"])
    for i in range(cfg.rows + 1):
        d.line((0, i * cell, cfg.cols * cell, i * cell), fill=COLOURS["grid"])
    for j in range(cfg.cols + 1):
        d.line((j * cell, 0, j * cell, cfg.rows * cell), fill=COLOURS["grid"])
    if worker is not None:
        d.rectangle(box(*worker, pad=cell // 8), fill=COLOURS["worker"])
    if part is not None:
        d.ellipse(box(*part, pad=cell // 4), fill=COLOURS["part"])
    if arm is not None:
        d.ellipse(box(*arm, pad=cell // 10), outline=COLOURS["arm"], width=max(2, cell // 8))
    text = caption if caption is not None else (outcome or "")
    d.text((3, cfg.rows * cell + 3), text, fill=COLOURS["text"])
    return np.asarray(img, dtype=np.uint8)


# ---------------------------------------------------------------------- the float trainer


@dataclass
class FloatResult:
    """A float run: ``records`` (:class:`sw.conveyor.EpisodeRecord`, returns as floats), ``q_arm`` and
    ``q_part`` float64 tables, ``steps``."""

    records: list
    q_arm: np.ndarray
    q_part: np.ndarray
    steps: int

    def success(self):
        """Cumulative success rate after each episode (the seed's Table 3 measure)."""
        caught = np.cumsum([r.outcome == CAUGHT for r in self.records])
        return caught / np.arange(1, len(self.records) + 1)


def train_conveyor(cfg=None, rewards=None, episodes=None, alpha_arm=None, alpha_part=None, gamma=None,
                   epsilon_start=None, epsilon_decay=None, epsilon_min=None, seed=0):
    """The seed's two Q-learners in float64 on a :class:`ConveyorEnv` (docs/spec.md 13.6).

    ``cfg`` the grid (None: the seed's); ``rewards`` reals (None: the seed's); ``episodes``, ``alpha_arm``,
    ``alpha_part``, ``gamma``, ``epsilon_*`` None: the seed's reals (200, 0.1, 0.9, 1.0, 0.99, 0.99, 0.05);
    ``epsilon_start`` is the first episode's epsilon, multiplied by the decay (floored) after each
    episode: the seed's sequence 0.99, 0.9801, ... from its 1.0 decayed before every episode;
    ``seed`` seeds numpy's generator (the worker and every epsilon draw). Returns a :class:`FloatResult`.
    """
    env = ConveyorEnv(cfg, rewards)
    episodes = SEED_EPISODES if episodes is None else episodes
    aa = SEED_ALPHA_ARM if alpha_arm is None else alpha_arm
    ap = SEED_ALPHA_PART if alpha_part is None else alpha_part
    g = SEED_GAMMA if gamma is None else gamma
    decay = SEED_EPSILON_DECAY if epsilon_decay is None else epsilon_decay
    floor = SEED_EPSILON_MIN if epsilon_min is None else epsilon_min
    qa = np.zeros((env.cfg.arm_states, 4))
    qp = np.zeros((env.cfg.part_states, 4))
    rng = np.random.default_rng(seed)
    env.reset(seed=int(rng.integers(2 ** 31)))
    eps = SEED_EPSILON_START if epsilon_start is None else epsilon_start
    records, steps = [], 0

    def choose(q, s):
        return int(rng.integers(4)) if rng.random() <= eps else int(np.argmax(q[s]))

    for episode in range(episodes):
        obs, info = env.reset()
        worker, ret = info["worker"], np.zeros(2)
        while True:
            sa, sp = obs["arm"], obs["part"]
            ca, cp = choose(qa, sa), choose(qp, sp)
            obs, r, terminated, truncated, info = env.step((ca, cp))
            ret += r
            ma = 0.0 if terminated else qa[obs["arm"]].max()
            mp = 0.0 if terminated else qp[obs["part"]].max()
            qa[sa, ca] += aa * (r[0] + g * ma - qa[sa, ca])
            qp[sp, cp] += ap * (r[1] + g * mp - qp[sp, cp])
            if terminated or truncated:
                records.append(EpisodeRecord(episode, info["outcome"], info["moves"], worker,
                                             float(ret[0]), float(ret[1])))
                steps += info["moves"]
                eps = max(eps * decay, floor)
                break
    return FloatResult(records, qa, qp, steps)


def success_curves(runs):
    """The cumulative success of each run (anything with ``success()``) as a (runs, episodes) array."""
    return np.array([r.success() for r in runs])


def curve_summary(curves, marks=None):
    """Mean, standard deviation, least and most over the runs of a (runs, episodes) array, and the
    figures at ``marks`` (default: the seed's Table 3 episodes) beside the seed's."""
    curves = np.asarray(curves, dtype=float)
    n = curves.shape[1]
    marks = [m for (m, _, _) in SEED_TABLE3] if marks is None else marks
    seed = {m: pct for (m, _, pct) in SEED_TABLE3}
    at = []
    for m in marks:
        if 1 <= m <= n:
            col = curves[:, m - 1]
            at.append({"episodes": m, "mean": float(col.mean()), "std": float(col.std()), "min": float(col.min()),
                       "max": float(col.max()), "seed_thesis": None if m not in seed else seed[m] / 100})
    return {"runs": int(curves.shape[0]), "episodes": int(n), "mean": curves.mean(0).tolist(),
            "std": curves.std(0).tolist(), "min": curves.min(0).tolist(), "max": curves.max(0).tolist(), "at": at}


def greedy_episode(cfg, q_arm, q_part, worker=None, seed=0, rewards=None):
    """One greedy episode (argmax, lowest code on a tie) of a learned pair: ``(states, outcome)``, the
    states a list of ``(arm, part, worker, moves)`` from the reset to the last move; ``worker`` the
    worker's cell (None: drawn with ``seed``)."""
    env = ConveyorEnv(cfg, rewards)
    obs, _ = env.reset(seed=seed, options=None if worker is None else {"worker": worker})
    states = [(env.arm, env.part, env.worker, 0)]
    while True:
        a = (int(np.argmax(q_arm[obs["arm"]])), int(np.argmax(q_part[obs["part"]])))
        obs, _, terminated, truncated, info = env.step(a)
        states.append((env.arm, env.part, env.worker, info["moves"]))
        if terminated or truncated:
            return states, info["outcome"]


def greedy_frames(cfg, q_arm, q_part, worker=None, seed=0, cell=32, rewards=None):
    """The frames (uint8 arrays) of :func:`greedy_episode` (same parameters; ``cell`` the pixels of a
    cell side). Returns ``(frames, outcome)``."""
    states, outcome = greedy_episode(cfg, q_arm, q_part, worker, seed, rewards)
    cfg = ConveyorConfig.make() if cfg is None else cfg
    frames = [draw_frame(cfg, arm, part, w, cell, caption=f"move {moves}"
                         + (f": {outcome}" if k == len(states) - 1 else ""))
              for k, (arm, part, w, moves) in enumerate(states)]
    return frames, outcome


def write_gif(frames, path, ms=400):
    """Write ``frames`` (uint8 arrays) as an animated GIF, ``ms`` milliseconds a frame, looping, the
    last frame held three times as long."""
    images = [Image.fromarray(f) for f in frames]
    durations = [ms] * (len(images) - 1) + [3 * ms]
    images[0].save(path, save_all=True, append_images=images[1:], duration=durations, loop=0)
