"""What one accelerator run is asked to do, checked against the hardware's limits.

Shared by every ``qaccel sim`` backend, so that each refuses the same inputs
with the same message.
"""

from dataclasses import dataclass

from .errors import UserError
from .prng import EPSILON_BITS

#: The thesis's counters are 8 bits wide; wider runs widen them (``--episode-bits``, ``--step-bits``).
DEFAULT_COUNTER_BITS = 8


def bits_for(n):
    """Unsigned width that holds ``n``."""
    return max(1, int(n).bit_length())


@dataclass(frozen=True)
class RunConfig:
    """``episodes`` and ``max_steps`` (>= 1), ``epsilon`` (16-bit threshold), ``seed``
    (non-zero 32-bit), ``slippery``, and the counter widths the gateware gets."""

    episodes: int
    max_steps: int
    epsilon: int = 0
    seed: int = 1
    slippery: bool = False
    episode_bits: int = DEFAULT_COUNTER_BITS
    step_bits: int = DEFAULT_COUNTER_BITS

    @classmethod
    def make(cls, episodes, max_steps, epsilon=0, seed=1, slippery=False,
             episode_bits=None, step_bits=None):
        """Validate and build. Counter widths default to the thesis's 8 bits, widened
        to fit ``episodes`` and ``max_steps``; widths given explicitly must fit them."""
        if episodes < 1:
            raise UserError(f"--episodes {episodes}: expected at least 1")
        if max_steps < 1:
            raise UserError(f"--max-steps {max_steps}: expected at least 1")
        if not 0 <= epsilon < 2 ** EPSILON_BITS:
            raise UserError(f"--epsilon {epsilon}: expected a 16-bit threshold 0..65535 "
                            f"(probability epsilon/65536)")
        if not 1 <= seed <= 0xFFFF_FFFF:
            raise UserError(f"--seed {seed}: expected a non-zero 32-bit value 1..4294967295 "
                            f"(xorshift32 stays at 0 forever)")
        widths = {}
        for field, n, given in (("episode", episodes, episode_bits), ("step", max_steps, step_bits)):
            need = bits_for(n)
            if need > 32:
                raise UserError(f"--{'episodes' if field == 'episode' else 'max-steps'} {n}: at most "
                                f"{2 ** 32 - 1} (the hardware counters are at most 32 bits wide)")
            if given is None:
                widths[field] = max(DEFAULT_COUNTER_BITS, need)
            elif not 1 <= given <= 32:
                raise UserError(f"--{field}-bits {given}: expected 1 to 32")
            elif given < need:
                raise UserError(f"--{'episodes' if field == 'episode' else 'max-steps'} {n} does not fit "
                                f"the {given}-bit {field} counter (at most {2 ** given - 1}); "
                                f"give --{field}-bits {need} or more")
            else:
                widths[field] = given
        return cls(episodes, max_steps, epsilon, seed, bool(slippery),
                   widths["episode"], widths["step"])
