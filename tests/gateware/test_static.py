"""The static variant (dynamic=False, the thesis's greedy-only architecture) obeys docs/spec.md section 4."""

import numpy as np
from hypothesis import given, settings, strategies as st

from conftest import random_q
from qaccel.maps import random_map
from qaccel.pack import pack
from qaccel.runconfig import RunConfig
from qaccel.backends.amaranth.inference import simulate_amaranth_jobs
from sw.model import run as model_run


@settings(max_examples=12)
@given(size=st.sampled_from([(4, 4), (8, 8), (5, 7), (1, 6)]), n=st.sampled_from([4, 8]),
       seed=st.integers(0, 2**32 - 1), episodes=st.integers(1, 5), max_steps=st.integers(1, 60),
       epsilon=st.integers(0, 65535), slippery=st.booleans())
def test_static_design_ignores_dynamic_inputs(size, n, seed, episodes, max_steps, epsilon, slippery):
    grid = random_map(*size, np.random.default_rng(seed))
    q = random_q(grid, n, seed)
    run = RunConfig.make(episodes, max_steps, epsilon, 12345, slippery)
    [(records, cycles)] = simulate_amaranth_jobs([(pack(grid, q), grid.start, run)], dynamic=False)
    want = model_run(grid, q, episodes, max_steps)  # greedy and deterministic whatever the inputs say
    assert records == want
    assert cycles == sum(r.steps for r in want) + 2
