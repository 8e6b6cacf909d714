"""What one accelerator run is asked to do, checked against the hardware's limits.

Shared by every ``qaccel sim`` backend, so that each refuses the same inputs
with the same message.
"""

from dataclasses import dataclass

from .ecc import check_mode
from .errors import FieldError
from .maps.starts import STARTS
from .prng import EPSILON_BITS

#: The inference tops (docs/spec.md section 4.2): the thesis's one-cycle step, the pipelined one.
ARCHS = ("thesis", "pipelined")
#: Cycles from start to done beyond the steps, with a consumer that is always ready (section 8.2).
RUN_LATENCY = {"thesis": 2, "pipelined": 5}

#: The thesis's counters are 8 bits wide; wider runs widen them (``--episode-bits``, ``--step-bits``).
DEFAULT_COUNTER_BITS = 8


def bits_for(n):
    """Unsigned width that holds ``n``."""
    return max(1, int(n).bit_length())


@dataclass(frozen=True)
class RunConfig:
    """``episodes`` and ``max_steps`` (>= 1), ``epsilon`` (16-bit threshold), ``seed``
    (non-zero 32-bit), ``slippery``, the counter widths the gateware gets, its
    architecture ``arch`` (one of :data:`ARCHS`), its number of ``agents`` (1, or 2 with
    ``arch="pipelined"``, docs/spec.md section 4.3) and the code of its memories ``ecc``
    (one of :data:`qaccel.ecc.MODES`, docs/spec.md section 10) and ``starts``, "fixed" or "random"
    (exploring starts, docs/spec.md section 11.2)."""

    episodes: int
    max_steps: int
    epsilon: int = 0
    seed: int = 1
    slippery: bool = False
    episode_bits: int = DEFAULT_COUNTER_BITS
    step_bits: int = DEFAULT_COUNTER_BITS
    arch: str = "thesis"
    agents: int = 1
    ecc: str = "none"
    starts: str = "fixed"

    @classmethod
    def make(cls, episodes, max_steps, epsilon=0, seed=1, slippery=False,
             episode_bits=None, step_bits=None, arch="thesis", agents=1, ecc="none", starts="fixed"):
        """Validate and build. Counter widths default to the thesis's 8 bits, widened
        to fit ``episodes`` and ``max_steps``; widths given explicitly must fit them.
        A bad field raises :class:`~qaccel.errors.FieldError` naming it (the CLI
        words it for its flag: ``max_steps`` is ``--max-steps``)."""
        if episodes < 1:
            raise FieldError("episodes", episodes, "at least 1")
        if max_steps < 1:
            raise FieldError("max_steps", max_steps, "at least 1")
        if not 0 <= epsilon < 2 ** EPSILON_BITS:
            raise FieldError("epsilon", epsilon, "a 16-bit threshold 0..65535 (probability epsilon/65536)")
        if not 1 <= seed <= 0xFFFF_FFFF:
            raise FieldError("seed", seed, "a non-zero 32-bit value 1..4294967295 (xorshift32 stays at 0 forever)")
        if arch not in ARCHS:
            raise FieldError("arch", arch, f"one of {', '.join(ARCHS)}")
        if agents not in (1, 2):
            raise FieldError("agents", agents, "1 or 2")
        if agents == 2 and arch != "pipelined":
            raise FieldError("agents", agents, "1 with --arch thesis (two agents need --arch pipelined)")
        check_mode(ecc)
        if starts not in STARTS:
            raise FieldError("starts", starts, f"one of {', '.join(STARTS)}")
        if agents == 2 and ecc != "none":
            raise FieldError("ecc", ecc, "none with --agents 2 (the two-agent top has no memory code)")
        widths = {}
        for field, count, n, given in (("episode", "episodes", episodes, episode_bits),
                                        ("step", "max_steps", max_steps, step_bits)):
            need = bits_for(n)
            if need > 32:
                raise FieldError(count, n, f"at most {2 ** 32 - 1} (the hardware counters are at most 32 bits wide)")
            if given is None:
                widths[field] = max(DEFAULT_COUNTER_BITS, need)
            elif not 1 <= given <= 32:
                raise FieldError(f"{field}_bits", given, "1 to 32")
            elif given < need:
                raise FieldError(count, n, f"a value that fits the {given}-bit {field} counter (at most "
                                           f"{2 ** given - 1}): it does not fit; give --{field}-bits {need} or more")
            else:
                widths[field] = given
        return cls(episodes, max_steps, epsilon, seed, bool(slippery),
                   widths["episode"], widths["step"], arch, agents, ecc, starts)
