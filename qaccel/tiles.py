"""Tile letters and their 2-bit hardware codes (docs/spec.md section 2, thesis 3.2.2)."""

import enum

import numpy as np


class Tile(enum.IntEnum):
    """A grid cell. The value is the 2-bit code stored in the environment SRAM."""

    S = 0b00  #: start
    T = 0b01  #: free tile
    O = 0b10  #: obstacle (ends the episode, reward 0)
    E = 0b11  #: end / goal (ends the episode, reward 1)
    W = 0b100  #: wall: a move into it is blocked (docs/spec.md section 11.1; 3-bit codes)


#: Width of a tile code in the environment SRAM of a map without walls.
TILE_BITS = 2
#: Width of a tile code in the environment SRAM of a map with walls (docs/spec.md section 11.1).
WALL_TILE_BITS = 3

#: Map letters accepted in files: the thesis letters and FrozenLake's synonyms.
LETTERS = {"S": Tile.S, "T": Tile.T, "O": Tile.O, "E": Tile.E,
           "W": Tile.W, "F": Tile.T, "H": Tile.O, "G": Tile.E}

#: Tile codes that end an episode.
TERMINAL = (Tile.O, Tile.E)

#: Tile codes an agent may stand on and start from.
FREE = (Tile.S, Tile.T)


def tile_bits(tiles):
    """The width of the environment memory's words for the tile array ``tiles``: 3 when it has a
    wall, else 2 (docs/spec.md section 11.1)."""
    return WALL_TILE_BITS if bool(np.any(np.asarray(tiles) == Tile.W)) else TILE_BITS
