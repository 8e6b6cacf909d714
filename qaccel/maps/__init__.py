"""Grid maps (docs/spec.md sections 2 and 11): the validated :class:`GridMap`, the text, Moving AI
and ROS formats, the built-in maps, cell names and shortest lengths, exploring starts and random maps.

One module a concept: ``grid`` (:class:`GridMap`, the text format, the checks every format shares),
``builtin``, ``movingai``, ``ros``, ``load`` (``--map`` by content), ``cells`` (names, breadth-first
lengths), ``starts`` (exploring starts), ``generate`` (random maps).
"""

from .builtin import BUILTIN
from .cells import cell_name, parse_cell_name, reachable, shortest_lengths
from .generate import random_map
from .grid import MAX_SIDE, THESIS_MAX_SIDE, GridMap, check_cell, finish, parse_map, parse_start
from .load import MapOptions, build_name, load_map
from .starts import STARTS, episode_start, exploring_start

__all__ = ["BUILTIN", "MAX_SIDE", "STARTS", "THESIS_MAX_SIDE", "GridMap", "MapOptions", "build_name",
           "cell_name", "check_cell", "episode_start", "exploring_start", "finish", "load_map",
           "parse_cell_name", "parse_map", "parse_start", "random_map", "reachable", "shortest_lengths"]
