"""Module-level task functions for tests/test_executor.py: the workers of a Dask cluster import them
(put tests/ and the repo root on their PYTHONPATH)."""

import time
from pathlib import Path

from qaccel.learnconfig import LearnConfig
from qaccel.maps import parse_map
from sw.learn import learn

#: The 2x2 map of the learning tasks.
TINY = "ST\nTE\n"


def square(x):
    """x * x."""
    return x * x


def learn_tiny(seed):
    """The model's learning run on :data:`TINY` (20 episodes of at most 8 steps, ``seed``), as plain values."""
    res = learn(parse_map(TINY), LearnConfig(episodes=20, max_steps=8, seed=seed))
    return res.records, res.q.tolist(), res.policy, res.saturated, res.updates, res.steps


def write_or_fail(args):
    """Write ``folder/<i>.done`` (after ``wait`` seconds of work) and return i; raise ValueError if ``i == bad``."""
    folder, i, bad = args
    if i == bad:
        raise ValueError(f"task {i} is the bad one")
    Path(folder, f"{i}.done").write_text(str(i))
    return i


def wait_for_file(args):
    """Return ``i`` once ``folder/<name>`` exists (``name`` None: at once); raise TimeoutError after 120 s."""
    folder, i, name = args
    deadline = time.monotonic() + 120
    while name is not None and not Path(folder, name).exists():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{name} never appeared")
        time.sleep(0.05)
    return i
