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
