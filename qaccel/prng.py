"""The xorshift32 PRNG and the two draws made from it (docs/spec.md section 7).

The generator advances exactly once per step, before the step is taken; ``r``
is the new state. Both the software model and the gateware follow this.
"""

MASK32 = 0xFFFF_FFFF

#: Width of the epsilon threshold: probability epsilon / 2**16.
EPSILON_BITS = 16


def xorshift32(x):
    """One xorshift32 step (shifts 13, 17, 5) of the 32-bit state ``x``."""
    x ^= (x << 13) & MASK32
    x ^= x >> 17
    x ^= (x << 5) & MASK32
    return x & MASK32


def explores(r, epsilon):
    """True when the epsilon-greedy block takes a random action: (r & 0xFFFF) < epsilon."""
    return (r & 0xFFFF) < epsilon


def random_action(r, n_actions):
    """The random action of an exploring step: (r >> 16) & (n_actions - 1)."""
    return (r >> 16) & (n_actions - 1)


def slip_draw(r):
    """k in {0, 1, 2}: 0 keeps the action, 1 its counter-clockwise, 2 its clockwise neighbour."""
    return (((r >> 19) & 0x1FFF) * 3) >> 13


#: Agent 1's seed is the run's seed XOR this (docs/spec.md section 4.3): 2^32 / golden ratio.
AGENT_SEED_XOR = 0x9E3779B9


def agent_seed(seed, agent):
    """The PRNG seed of ``agent`` (0, 1, ...) in a run seeded with ``seed``: ``seed`` for agent 0,
    otherwise ``seed ^ (agent * 0x9E3779B9 mod 2^32)``, or that multiple itself if the XOR is 0
    (docs/spec.md sections 4.3 and 9.7; never 0, since 0x9E3779B9 is odd)."""
    if agent == 0:
        return seed
    k = (agent * AGENT_SEED_XOR) & MASK32
    s = (seed ^ k) & MASK32
    return s or k


#: Draws of an exploring start before the fallback cell (docs/spec.md section 11.2).
START_DRAWS = 16


def start_cell(r, rows, cols):
    """The cell an exploring-start draw ``r`` names: (((r >> 16) * rows) >> 16, ((r & 0xFFFF) * cols) >> 16)."""
    return ((r >> 16) * rows) >> 16, ((r & 0xFFFF) * cols) >> 16


def tie_index(r, k):
    """Which of ``k`` tied actions (in code order, from 0) a step with draw ``r`` takes under
    ``--ties random`` (docs/spec.md section 11.3): (((r >> 16) & 7) * k) >> 3."""
    return (((r >> 16) & 7) * k) >> 3
