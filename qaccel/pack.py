"""Packing a map and a Q-table into memory images (docs/spec.md section 6).

``env.hex`` holds one tile code per line (2 bits, 3 with walls: docs/spec.md section 11.1), ``policy.hex`` one
"action:value" word per line, both in hardware address order and readable by
Verilog ``$readmemh``; ``image.json`` records the geometry, the word layout and
the quantisation (V, F, saturation, worst error).
"""

import json
from dataclasses import dataclass, field
from pathlib import Path


from .actions import action_set
from .errors import UserError
from .memmap import MemMap
from .tiles import TILE_BITS, Tile
from .word import DEFAULT_VALUE_BITS, greedy_actions, pack_word, quantise


@dataclass
class Image:
    """Packed memories: ``env`` and ``policy`` word lists (length ``memmap.depth``) and ``meta``."""

    memmap: MemMap
    n_actions: int
    value_bits: int
    env: list
    policy: list
    meta: dict = field(default_factory=dict)

    @property
    def word_bits(self):
        return action_set(self.n_actions).bits + self.value_bits

    @property
    def tile_bits(self):
        """The environment word width: 2, or 3 for a map with walls (docs/spec.md section 11.1)."""
        return self.meta.get("tile_bits", TILE_BITS)


def unused_env_code(grid):
    """The code of the environment words that belong to no cell: an obstacle, or with walls a wall."""
    return int(Tile.W if grid.has_walls else Tile.O)


def env_words(grid):
    """The environment SRAM image of ``grid``: one tile code per address, unused words
    :func:`unused_env_code`."""
    mm = MemMap(grid.rows, grid.cols)
    env = [unused_env_code(grid)] * mm.depth
    for a in range(grid.rows):
        for b in range(grid.cols):
            env[mm.address(a, b)] = int(grid.tiles[a, b])
    return env


def pack(grid, q, value_bits=DEFAULT_VALUE_BITS, frac_bits=None):
    """Pack ``grid`` and the Q-table ``q`` (docs/spec.md section 3 code order) into an :class:`Image`."""
    n_actions = q.shape[1]
    acts = action_set(n_actions)
    if not 1 <= value_bits <= 32:
        raise UserError(f"--value-bits {value_bits}: expected 1 to 32")
    if frac_bits is not None and not 0 <= frac_bits < 64:
        raise UserError(f"--frac-bits {frac_bits}: expected 0 to 63")
    mm = MemMap(grid.rows, grid.cols)
    actions = greedy_actions(q)
    quant = quantise(q.max(axis=1), value_bits, frac_bits)
    env = env_words(grid)
    policy = [0] * mm.depth
    for a in range(grid.rows):
        for b in range(grid.cols):
            s = grid.state(a, b)
            policy[mm.address(a, b)] = pack_word(actions[s], quant.ints[s], value_bits)
    meta = {
        "map": grid.name, "letters": grid.letters(), "rows": grid.rows, "cols": grid.cols,
        "start": list(grid.start), "n_actions": n_actions, "action_bits": acts.bits,
        "value_bits": value_bits, "frac_bits": quant.frac_bits,
        "word_bits": acts.bits + value_bits,
        "saturated_rows": quant.saturated, "max_quant_error": quant.max_error,
        "address": "(a << col_bits) | b", "row_bits": mm.row_bits, "col_bits": mm.col_bits,
        "depth": mm.depth, "unused_env_code": unused_env_code(grid), "unused_policy_word": 0,
        "tile_codes": {t.name: int(t) for t in Tile if t != Tile.W or grid.has_walls},
        "tile_bits": grid.tile_bits,
        # exploring starts (docs/spec.md section 11.2): the cell the host puts on start_a/start_b
        "first_free": list(grid.first_free() or grid.start),
        "env_hex": "env.hex", "policy_hex": "policy.hex",
    }
    return Image(mm, n_actions, value_bits, env, policy, meta)


def saturation_warning(image):
    """The sentence to print when row maxima saturated at V bits, or None."""
    m = image.meta
    if not m["saturated_rows"]:
        return None
    return (f"warning: {m['saturated_rows']} row maxima saturated at V={m['value_bits']} bits "
            f"(worst error {m['max_quant_error']:.3g}; recorded in image.json); give a larger --value-bits")


def _hex_lines(words, bits):
    digits = max(1, (bits + 3) // 4)
    return "".join(f"{w:0{digits}x}\n" for w in words)


def write_image(image, outdir, design=None):
    """Write ``env.hex``, ``policy.hex`` and ``image.json`` into ``outdir``; return the paths.
    ``design`` (a dict) adds the fields of the design the images are written for (the counter and
    port widths, :func:`qaccel.backends.verilog.design_meta`) after ``image.meta``'s."""
    out = Path(outdir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = {name: out / name for name in ("env.hex", "policy.hex", "image.json")}
        paths["env.hex"].write_text(_hex_lines(image.env, image.tile_bits))
        paths["policy.hex"].write_text(_hex_lines(image.policy, image.word_bits))
        paths["image.json"].write_text(json.dumps({**image.meta, **(design or {})}, indent=2) + "\n")
    except OSError as err:
        raise UserError(f"output directory {outdir}: cannot write the memory images ({err.strerror})") from None
    return paths


def read_hex(path):
    """The words of a ``$readmemh`` file written by :func:`write_image`."""
    return [int(line, 16) for line in Path(path).read_text().split()]
