"""Gymnasium FrozenLake as the outside reference for the thesis environment.

Runs a greedy policy (given in SPEC action codes) in ``FrozenLake-v1`` -- the
environment the thesis trained and tested in -- and counts the goals.
"""

import numpy as np

from qaccel.actions import GYM_TO_OURS
from qaccel.word import greedy_actions


def gymnasium_success(q, episodes, seed, map_name="4x4", slippery=True):
    """Greedy success rate of the Q-table ``q`` (SPEC column order) over ``episodes``
    episodes of Gymnasium's ``FrozenLake-v1`` (its own 100/200-step limit), seeded with ``seed``."""
    import gymnasium as gym

    gym_action = np.asarray(GYM_TO_OURS)[greedy_actions(q)]  # our code -> Gymnasium's column
    env = gym.make("FrozenLake-v1", map_name=map_name, is_slippery=slippery)
    env.reset(seed=seed)
    wins = 0
    for _ in range(episodes):
        s, _ = env.reset()
        while True:
            s, r, terminated, truncated, _ = env.step(int(gym_action[s]))
            if terminated or truncated:
                break
        wins += int(r > 0)
    env.close()
    return wins / episodes
