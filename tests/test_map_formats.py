"""The robotics map formats of docs/spec.md section 11.5 read by qaccel.maps: the real Moving AI and ROS maps
of maps/, a scenario, hand-made PGM files whose cells are worked out by hand, and every bad input (exit 2
naming the file and line, or the flag)."""

from pathlib import Path

import numpy as np
import pytest

from qaccel.errors import UserError
from qaccel.maps import MapOptions, load_map
from qaccel.maps import ros
from qaccel.tiles import Tile

MAPS = Path(__file__).resolve().parents[1] / "maps"
MAZE = MAPS / "movingai" / "maze-32-32-2.map"
SCEN = MAPS / "movingai" / "maze-32-32-2.map.scen"
TURTLE = MAPS / "ros" / "turtlebot3_world.yaml"
T, W, E = int(Tile.T), int(Tile.W), int(Tile.E)


def load(spec, **opts):
    return load_map(str(spec), opts=MapOptions(**opts))


def refused(spec, *needles, **opts):
    """load(spec, **opts) raises a UserError whose message holds every needle; the message."""
    with pytest.raises(UserError) as info:
        load(spec, **opts)
    for needle in needles:
        assert needle in str(info.value), str(info.value)
    return str(info.value)


# ---------------------------------------------------------------- Moving AI

def test_maze_reads_as_32x32_with_its_walls():
    lines = MAZE.read_text().splitlines()
    assert lines[:4] == ["type octile", "height 32", "width 32", "map"]
    walls = sum(line.count("@") for line in lines[4:])  # the file has only '@' and '.'
    assert walls + sum(line.count(".") for line in lines[4:]) == 32 * 32
    grid = load(MAZE, goals=((1, 1),), random_starts=True)
    assert (grid.rows, grid.cols) == (32, 32)
    assert int(np.sum(grid.tiles == W)) == walls
    assert grid.tiles[1, 1] == E and int(np.sum(grid.tiles == E)) == 1
    assert int(np.sum(grid.tiles == T)) == 32 * 32 - walls - 1
    for a, line in enumerate(lines[4:]):  # cell by cell: '@' a wall, '.' free (the goal aside)
        for b, ch in enumerate(line):
            assert (grid.tiles[a, b] == W) == (ch == "@")
    assert grid.start == (1, 2)  # no S: with random starts the first free cell stands in
    assert grid.has_walls and grid.tile_bits == 3


def test_maze_without_start_or_goal_is_refused():
    refused(MAZE, "no goal", "--goal")
    refused(MAZE, "no start", goals=((1, 1),))


def test_goal_and_start_on_a_moving_ai_map():
    grid = load(MAZE, goals=((1, 1), (31, 31)), start=(2, 2))
    assert grid.start == (2, 2) and grid.tiles[2, 2] == T  # the start's letter stays T
    assert grid.tiles[1, 1] == E and grid.tiles[31, 31] == E
    refused(MAZE, "--goal 0,0", "wall", goals=((0, 0),), start=(2, 2))
    refused(MAZE, "--goal 32,1", "outside the 32x32 grid", goals=((32, 1),), start=(2, 2))
    refused(MAZE, "--start 0,5", "wall", goals=((1, 1),), start=(0, 5))


def test_scenario_gives_start_and_goal():
    # problem 0: start x 1, y 1; goal x 31, y 1 (x the column)
    grid = load(MAZE, scen=str(SCEN))
    assert grid.start == (1, 1) and grid.tiles[1, 31] == E and int(np.sum(grid.tiles == E)) == 1
    # problem 2 (the fourth line): start x 7, y 4; goal x 20, y 20
    grid = load(MAZE, scen=str(SCEN), scen_index=2)
    assert grid.start == (4, 7) and grid.tiles[20, 20] == E
    assert load(MAZE, scen=str(SCEN), scen_index=1, goals=((1, 1),)).tiles[1, 1] == E  # --goal adds a goal


GOOD = "type octile\nheight 3\nwidth 4\nmap\n....\n.@G.\nS.T.\n"


def test_letters_of_a_small_moving_ai_map(tmp_path):
    path = tmp_path / "small.map"
    path.write_text(GOOD.replace("\n", "\r\n") + "\n\n")  # CRLF and blank lines at the end
    grid = load(path, goals=((0, 0),), start=(2, 0))
    # '.', 'G', 'S' are free (T: no goal, no start); '@' and 'T' (a tree) are walls
    assert grid.tiles.tolist() == [[E, T, T, T], [T, W, T, T], [T, T, W, T]]


@pytest.mark.parametrize("text, needles", [
    (GOOD.replace(".@G.", ".@x."), ["line 6, column 3", "'x'"]),
    (GOOD.replace(".@G.", ".@G"), ["line 6", "3 characters", "width 4"]),
    (GOOD.replace(".@G.", ".@G.."), ["line 6", "5 characters"]),
    (GOOD.replace("width 4\n", ""), ["line 3", "'map'", "expected 'width N'"]),
    (GOOD.replace("height 3\n", ""), ["line 2", "expected 'height N'"]),
    (GOOD.replace("map\n", ""), ["line 4", "expected 'map'"]),
    (GOOD.replace("type octile", "type tile"), ["line 1", "expected 'type octile'"]),
    (GOOD.replace("height 3", "height three"), ["line 2", "a whole number"]),
    (GOOD.replace("height 3", "height ²"), ["line 2", "a whole number"]),
    (GOOD.replace("S.T.\n", ""), ["line 7", "missing", "expected height 3"]),
    (GOOD + "....\n", ["line 8", "beyond height 3"]),
    (GOOD.replace("height 3", "height 0"), ["0x4"]),
    (GOOD.replace("width 4", "width 300"), ["3x300", "256x256"]),
    ("type octile\nheight 3\n", ["line 3", "missing"]),
])
def test_bad_moving_ai_maps_name_the_file_and_line(tmp_path, text, needles):
    path = tmp_path / "bad.map"
    path.write_text(text)
    refused(path, str(path), *needles, goals=((0, 0),), start=(2, 0))


def _scen(tmp_path, *lines):
    path = tmp_path / "p.scen"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.mark.parametrize("lines, index, needles", [
    (["version 1", "0\tm.map\t32\t32\t1\t1\t31\t1\t44"], 1, ["--scen-index 1", "1 problems (0..0)"]),
    (["version 1", "0\tm.map\t32\t32\t1\t1\t31\t1\t44"], -1, ["--scen-index -1"]),
    (["version 1", "0\tm.map\t64\t64\t1\t1\t31\t1\t44"], 0, ["line 2", "64x64", "the map is 32x32"]),
    (["version 1", "0\tm.map\t32\t16\t1\t1\t31\t1\t44"], 0, ["line 2", "32x16"]),
    (["version 1", "", "0\tm.map\t32\t32\t0\t0\t31\t1\t44"], 0, ["line 3", "start (0,0)", "wall"]),
    (["version 1", "0\tm.map\t32\t32\t1\t1\t40\t1\t44"], 0, ["line 2", "goal (1,40)", "outside"]),
    (["version 1", "0\tm.map\t32\t32\t1\t1\t31"], 0, ["line 2", "7 fields", "expected 9"]),
    (["version 1", "0\tm.map\t32\t32\t1.5\t1\t31\t1\t44"], 0, ["line 2", "whole numbers"]),
    (["version 2", "0\tm.map\t32\t32\t1\t1\t31\t1\t44"], 0, ["line 1", "version 1"]),
])
def test_bad_scenarios_name_the_file_and_line(tmp_path, lines, index, needles):
    path = _scen(tmp_path, *lines)
    needles = needles if needles[0].startswith("--") else [path, *needles]
    refused(MAZE, *needles, scen=path, scen_index=index)


def test_scenario_conflicts(tmp_path):
    refused(MAZE, "--start and --scen", scen=str(SCEN), start=(1, 1))
    refused(MAZE, "--scen", "cannot read", scen=str(tmp_path / "none.scen"))
    refused(MAZE, "--scen-index", "only with --scen", scen_index=1, goals=((1, 1),), start=(1, 2))


@pytest.mark.parametrize("opts, flag", [({"cell_size": 0.2}, "--cell-size"), ({"goal_xy": ((0.0, 0.0),)}, "--goal-xy"),
                                        ({"start_xy": (0.0, 0.0)}, "--start-xy")])
def test_ros_options_on_a_moving_ai_map_are_refused(opts, flag):
    refused(MAZE, flag, "only for ROS maps", "Moving AI", goals=((1, 1),), start=(1, 2), **opts)


@pytest.mark.parametrize("opts, flag", [({"cell_size": 0.2}, "--cell-size"), ({"scen": str(SCEN)}, "--scen"),
                                        ({"start_xy": (0.0, 0.0)}, "--start-xy")])
def test_format_options_on_a_text_map_are_refused(tmp_path, opts, flag):
    refused("thesis4x4", flag, "only for", "thesis4x4 is a text map", **opts)
    text = tmp_path / "m.txt"
    text.write_text("SE\n")
    refused(text, flag, "text map", **opts)


def test_goal_on_text_maps():
    grid = load("thesis4x4", goals=((0, 1), (3, 0)))
    assert grid.tiles[0, 1] == E and grid.tiles[3, 0] == E and grid.tiles[3, 3] == E
    assert grid.letters()[0] == "SETT"


# ---------------------------------------------------------------- ROS

def _turtle_expected(k):
    """The turtlebot3 map's cells at k pixels a cell, from the PGM bytes read here (not by qaccel)."""
    data = (MAPS / "ros" / "turtlebot3_world.pgm").read_bytes()
    header = b"P5\n# CREATOR: map_saver.cpp 0.050 m/pix\n384 384\n255\n"
    assert data.startswith(header) and len(data) == len(header) + 384 * 384
    pixels = np.frombuffer(data[len(header):], dtype=np.uint8).astype(int).reshape(384, 384)
    free = (255 - pixels) < 255 * 0.196  # the YAML: negate 0, free_thresh 0.196
    n = 384 // k
    return np.array([[T if free[a * k:(a + 1) * k, b * k:(b + 1) * k].all() else W for b in range(n)]
                     for a in range(n)])


def test_turtlebot_at_20_cm_is_96x96():
    grid = load(TURTLE, cell_size=0.2, goal_xy=((0.51, 0.51),), random_starts=True)
    assert (grid.rows, grid.cols) == (96, 96)
    want = _turtle_expected(4)
    # (0.51, 0.51) m: pixel column floor(10.51 / 0.05) = 210, row 383 - 210 = 173: cell (43, 52)
    assert want[43, 52] == T
    want[43, 52] = E
    assert np.array_equal(grid.tiles, want)
    assert 0 < int(np.sum(want == T)) < 96 * 96 // 2 and want[0, 0] == W  # unknown space (205) is a wall


def test_turtlebot_at_one_pixel_is_too_big():
    refused(TURTLE, "384x384", "256x256", "--cell-size 0.1", cell_size=0.05, goals=((0, 0),))
    refused(TURTLE, "384x384", "256x256", goals=((0, 0),))  # no --cell-size: one pixel a cell


# A 5-wide, 3-high image: 254 free, 205 unknown, 0 occupied (free_thresh 0.196: free when 255 - x < 49.98,
# x >= 206; occupied_thresh 0.65: occupied when 255 - x > 165.75, x <= 89).
PIXELS = [[254, 254, 254, 254, 254],
          [254, 254, 205, 254, 254],
          [254, 254, 254, 254, 0]]


def tiny(tmp_path, kind="P5", negate=0, resolution=0.5, origin="[-1.0, 2.0, 0.0]", fields=None, image=None):
    """Write the tiny map (its PGM as ``kind``) and its YAML; the YAML's path."""
    flat = [v for row in PIXELS for v in row]
    if kind == "P5":
        data = b"P5\n# a comment\n5 3\n255\n" + bytes(flat)
    else:
        data = ("P2\n5 3\n# a comment\n255\n" + "\n".join(" ".join(map(str, row)) for row in PIXELS) + "\n").encode()
    (tmp_path / "tiny.pgm").write_bytes(data if image is None else image)
    meta = {"image": "tiny.pgm", "resolution": resolution, "origin": origin, "negate": negate,
            "occupied_thresh": 0.65, "free_thresh": 0.196, **(fields or {})}
    path = tmp_path / "tiny.yaml"
    path.write_text("".join(f"{k}: {v}\n" for k, v in meta.items() if v is not None))
    return path


@pytest.mark.parametrize("kind", ["P5", "P2"])
def test_tiny_pgm_one_pixel_a_cell(tmp_path, kind):
    m = ros.read(tiny(tmp_path, kind))
    assert m.tiles.tolist() == [[T, T, T, T, T], [T, T, W, T, T], [T, T, T, T, W]]
    assert (m.k, m.height_px, m.width_px) == (1, 3, 5)


@pytest.mark.parametrize("kind", ["P5", "P2"])
def test_tiny_pgm_negated(tmp_path, kind):
    # negate 1: free when x < 49.98: only the 0 pixel; 205 and 254 are occupied (x > 165.75)
    m = ros.read(tiny(tmp_path, kind, negate=1))
    assert m.tiles.tolist() == [[W] * 5, [W] * 5, [W, W, W, W, T]]


@pytest.mark.parametrize("kind", ["P5", "P2"])
def test_tiny_pgm_two_pixels_a_cell(tmp_path, kind):
    # k = 2 from the top-left corner: blocks rows 0-1 | row 2 (partial) x columns 0-1 | 2-3 | 4 (partial).
    # Rows 0-1: columns 0-1 all free: T; 2-3 hold the unknown 205: W; column 4 (254, 254): T.
    # Row 2: columns 0-1: T; 2-3: T; column 4 is the occupied 0: W.
    m = ros.read(tiny(tmp_path, kind), cell_size=1.0)
    assert m.k == 2 and m.tiles.tolist() == [[T, W, T], [T, T, W]]
    assert ros.read(tiny(tmp_path, kind, negate=1), cell_size=1.0).tiles.tolist() == [[W, W, W], [W, W, T]]


def test_tiny_goal_and_start_in_metres(tmp_path):
    path = tiny(tmp_path)
    # resolution 0.5, origin (-1, 2), 3 pixels high. (0.3, 2.2): px = floor(1.3 / 0.5) = 2,
    # py = 3 - 1 - floor(0.2 / 0.5) = 2. (-0.9, 3.4): px = floor(0.1 / 0.5) = 0, py = 2 - floor(1.4 / 0.5) = 0.
    grid = load(path, goal_xy=((0.3, 2.2),), start_xy=(-0.9, 3.4))
    assert grid.tiles[2, 2] == E and grid.start == (0, 0)
    # at k = 2 the same points are the cells (2 // 2, 2 // 2) = (1, 1) and (0, 0)
    grid = load(path, cell_size=1.0, goal_xy=((0.3, 2.2),), start_xy=(-0.9, 3.4))
    assert grid.tiles.tolist() == [[T, W, T], [T, E, W]] and grid.start == (0, 0)
    # two goals, and no start: with random starts the first free cell stands in
    grid = load(path, goal_xy=((0.3, 2.2), (-0.9, 3.4)), random_starts=True)
    assert grid.tiles[2, 2] == E and grid.tiles[0, 0] == E and grid.start == (0, 1)


def test_tiny_bad_goals_and_starts(tmp_path):
    path = tiny(tmp_path)
    # (1.3, 2.4): px = floor(2.3 / 0.5) = 4, py = 2 - 0 = 2: at k = 2 the cell (1, 2), the W of the 0 pixel
    refused(path, "--goal-xy 1.3,2.4", "goal (1,2)", "wall", cell_size=1.0, goal_xy=((1.3, 2.4),), start=(0, 0))
    refused(path, "--goal-xy 0.1,2.6", "wall", goal_xy=((0.1, 2.6),), start=(0, 0))  # pixel (1, 2): 205
    refused(path, "--start-xy 5,2.1", "outside", "pixel column 12", start_xy=(5.0, 2.1), goals=((0, 0),))
    refused(path, "--start-xy -1.1,2.1", "outside", "pixel column -1", start_xy=(-1.1, 2.1), goals=((0, 0),))
    refused(path, "--start-xy -0.9,3.6", "outside", "row -1", start_xy=(-0.9, 3.6), goals=((0, 0),))
    refused(path, "--start 3,0", "outside the 3x5 grid", start=(3, 0), goals=((0, 0),))
    refused(path, "--start 2,0", "outside the 2x3 grid", cell_size=1.0, start=(2, 0), goals=((0, 0),))
    refused(path, "--start and --start-xy", start=(0, 0), start_xy=(-0.9, 3.4), goals=((0, 1),))


@pytest.mark.parametrize("cell_size", [0.7, 0.3, 1.2, 0.0, -1.0, float("nan"), float("inf")])
def test_cell_size_not_a_multiple_of_the_resolution(tmp_path, cell_size):
    refused(tiny(tmp_path), "--cell-size", "whole multiple", "resolution 0.5", cell_size=cell_size, goals=((0, 0),))


@pytest.mark.parametrize("image, needles", [
    (b"P5\n5 3\n255\n" + bytes(14), ["not a PGM that parses", "truncated", "15 pixel values"]),
    (b"P5\n5 3\n", ["not a PGM that parses", "maxval"]),
    (b"\x89PNG\r\n\x1a\n" + bytes(20), ["not a PGM that parses", "P2 or P5"]),
    (b"P6\n5 3\n255\n" + bytes(45), ["P2 or P5"]),
    (b"P5\n5 3\n65535\n" + bytes(30), ["maxval 65535", "expected", "255"]),
    (b"P2\n5 3\n255\n" + b"1 " * 14, ["not a PGM that parses", "15 pixel values"]),
    (b"P2\n5 3\n255\n" + b"300 " * 15, ["not a PGM that parses", "0..255"]),
    (b"", ["not a PGM that parses"]),
])
def test_a_pgm_that_does_not_parse(tmp_path, image, needles):
    refused(tiny(tmp_path, image=image), "tiny.yaml", "tiny.pgm", *needles, goals=((0, 0),))


@pytest.mark.parametrize("fields, needles", [
    ({"image": "missing.pgm"}, ["missing.pgm", "no such file"]),
    ({"free_thresh": None}, ["'free_thresh' is missing"]),
    ({"resolution": None}, ["'resolution' is missing"]),
    ({"origin": None}, ["'origin' is missing"]),
    ({"free_thresh": 0.7}, ["free_thresh 0.7", "occupied_thresh 0.65"]),
    ({"resolution": 0}, ["'resolution'", "> 0"]),
    ({"resolution": ".nan"}, ["'resolution'", "a number"]),
    ({"resolution": "fine"}, ["'resolution'", "a number"]),
    ({"origin": "[1.0]"}, ["'origin'", "[x, y, yaw]"]),
    ({"origin": "[.inf, 0, 0]"}, ["'origin'"]),
    ({"negate": 2}, ["'negate'", "0 or 1"]),
    ({"image": 7}, ["'image'"]),
])
def test_bad_yaml(tmp_path, fields, needles):
    refused(tiny(tmp_path, fields=fields), "tiny.yaml", *needles, goals=((0, 0),))


def test_yaml_that_is_not_a_mapping(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("- 1\n- 2\n")
    refused(path, "m.yaml", "YAML mapping")
    path.write_text("image: [unclosed\n")
    refused(path, "m.yaml", "not a YAML file")


def test_scen_on_a_ros_map_is_refused(tmp_path):
    refused(tiny(tmp_path), "--scen", "only for Moving AI maps", "ROS", scen=str(SCEN), goals=((0, 0),))
