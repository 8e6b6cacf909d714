"""What a formal check is about: the property names and the accelerator instance (docs/formal.md)."""

from dataclasses import dataclass

__all__ = ["PROPERTIES", "ALIASES", "property_name", "FormalConfig", "DEFAULT_CONFIG"]

#: The properties, in the order of docs/formal.md (a)..(f).
PROPERTIES = ("position", "step_bound", "episode_length", "record_count", "stream", "prng_nonzero")
#: Letters of the issue for the properties.
ALIASES = dict(zip("abcdef", PROPERTIES))


def property_name(p):
    """The name in :data:`PROPERTIES` of ``p``, a name or a letter a..f; ValueError otherwise."""
    name = ALIASES.get(p, p)
    if name not in PROPERTIES:
        raise ValueError(f"unknown property {p!r}; expected one of {', '.join(PROPERTIES)} "
                         f"or a letter a..f")
    return name


@dataclass(frozen=True)
class FormalConfig:
    """The accelerator instance a proof is about.

    ``rows`` x ``cols`` grid, ``n_actions`` (4 or 8), value width V and the
    counter widths. A grid side that is not a power of two makes the position
    property non-trivial (a coordinate register could hold a value outside
    the grid).
    """

    rows: int = 3
    cols: int = 5
    n_actions: int = 4
    value_bits: int = 2
    episode_bits: int = 3
    step_bits: int = 3
    arch: str = "thesis"     # the top (docs/spec.md 4.2, 4.3): "thesis" or "pipelined"
    agents: int = 1          # 2: the two-agent top (no trace: the record properties only)

    @property
    def name(self):
        top = "" if self.arch == "thesis" else f"_{self.arch}" + ("" if self.agents == 1 else f"x{self.agents}")
        return (f"{self.rows}x{self.cols}_a{self.n_actions}_v{self.value_bits}"
                f"_e{self.episode_bits}_s{self.step_bits}{top}")


#: The default instance: 3x5 grid, 4 actions, V = 2, 3-bit episode and step counters.
DEFAULT_CONFIG = FormalConfig()
