"""The per-episode record (docs/spec.md section 5), defined once.

The software model builds :class:`Record` objects, the gateware streams them
as :func:`layout` structs, and every backend's decoder turns what its
simulator printed or sampled back into :class:`Record` objects with
:meth:`Record.of` or :func:`decode`. ``qaccel sim --json`` prints
:meth:`Record.as_dict` (the columns of thesis Tables 3.2 and 3.3).
"""

from dataclasses import dataclass

from amaranth.hdl import unsigned
from amaranth.lib import data

from .tiles import TILE_BITS, Tile

#: Record fields in layout order, least significant first.
FIELDS = ("episode", "last_tile", "steps", "reward")
#: The field a design with a memory code has after those (docs/spec.md section 10.2).
ECC_FIELD = "ecc_error"


@dataclass(frozen=True)
class Record:
    """One episode: its index, the tile it ended on, its step count and its reward (1 on E, else 0),
    the agent that ran it (0, or 0/1 in a two-agent run, docs/spec.md section 4.3) and ``ecc_error``,
    1 when the hardware marked it as having used an uncorrectable memory word (docs/spec.md section
    10.2; always 0 from the model and from a design without a code)."""

    episode: int
    last_tile: Tile
    steps: int
    reward: int
    agent: int = 0
    ecc_error: int = 0

    @classmethod
    def of(cls, episode, tile, steps, agent=0, ecc_error=0):
        """The record of an episode that ended on ``tile`` (a code or :class:`Tile`) after ``steps`` steps."""
        tile = Tile(int(tile))
        return cls(int(episode), tile, int(steps), int(tile == Tile.E), int(agent), int(ecc_error))

    @classmethod
    def from_dict(cls, d):
        """The inverse of :meth:`as_dict`."""
        return cls(int(d["episode"]), Tile[d["last_tile"]], int(d["steps"]), int(d["reward"]),
                   int(d.get("agent", 0)), int(d.get(ECC_FIELD, 0)))

    def as_dict(self, agent=False, ecc=False):
        """``{"episode": i, "last_tile": "S"|"T"|"O"|"E", "steps": n, "reward": 0|1}``, with
        ``"agent"`` too when ``agent`` (the records of a two-agent run) and ``"ecc_error": 0|1``
        when ``ecc`` (a design with a memory code)."""
        d = {"episode": self.episode, "last_tile": self.last_tile.name, "steps": self.steps,
             "reward": self.reward}
        if agent:
            d["agent"] = self.agent
        if ecc:
            d[ECC_FIELD] = self.ecc_error
        return d


def layout(episode_bits, step_bits, agent_bits=0, ecc=False):
    """The record as an :class:`amaranth.lib.data.StructLayout`, fields least significant first:
    ``episode`` (episode_bits), ``last_tile`` (2, a :class:`Tile` code), ``steps`` (step_bits), ``reward`` (1),
    with ``agent_bits`` (1 in a two-agent run) ``agent``, and with ``ecc`` (a design with a memory code)
    ``ecc_error`` (1)."""
    fields = {
        "episode": unsigned(episode_bits),
        "last_tile": unsigned(TILE_BITS),
        "steps": unsigned(step_bits),
        "reward": unsigned(1),
    }
    if agent_bits:
        fields["agent"] = unsigned(agent_bits)
    if ecc:
        fields[ECC_FIELD] = unsigned(1)
    return data.StructLayout(fields)


def field_slices(episode_bits, step_bits, agent_bits=0, ecc=False):
    """``{field: (offset, width)}`` of :func:`layout`, for decoders outside Amaranth (the testbenches)."""
    lay = layout(episode_bits, step_bits, agent_bits, ecc)
    names = FIELDS + (("agent",) if agent_bits else ()) + ((ECC_FIELD,) if ecc else ())
    return {name: (lay[name].offset, lay[name].width) for name in names}


def decode(payload, episode_bits, step_bits, agent_bits=0, ecc=False):
    """The :class:`Record` packed in the integer ``payload`` of a :func:`layout` struct."""
    f = {name: (int(payload) >> off) & ((1 << w) - 1)
         for name, (off, w) in field_slices(episode_bits, step_bits, agent_bits, ecc).items()}
    return Record(f["episode"], Tile(f["last_tile"]), f["steps"], f["reward"], f.get("agent", 0),
                  f.get(ECC_FIELD, 0))


def by_agent(records):
    """``records`` in the order every backend reports them: agent 0's, then agent 1's, each agent's in
    the order it produced them (docs/spec.md section 4.3)."""
    return sorted(records, key=lambda r: r.agent)


def as_dicts(records, agent=False, ecc=False):
    """``[r.as_dict(agent, ecc) for r in records]``: the JSON form of a run's records."""
    return [r.as_dict(agent, ecc) for r in records]


def success_rate(records):
    """The share of ``records`` that reached the goal (reward 1 each, docs/spec.md section 5); 0 for none."""
    return sum(r.reward for r in records) / len(records) if records else 0.0
