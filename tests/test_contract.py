"""The shared contract: tiles, action sets, PRNG, maps, policy words, packing."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from qaccel.actions import ACTIONS4, ACTIONS8, GYM_TO_OURS, action_set
from qaccel.errors import UserError
from qaccel.maps import BUILTIN, load_map, parse_map, random_map, reachable
from qaccel.memmap import MemMap
from qaccel.pack import pack, read_hex, write_image
from qaccel.prng import explores, random_action, slip_draw, xorshift32
from qaccel.qtable import from_gymnasium
from qaccel.tiles import Tile
from qaccel.word import greedy_actions, pack_word, quantise, unpack_word


def test_tile_codes_are_the_thesis_codes():
    assert (Tile.S, Tile.T, Tile.O, Tile.E) == (0b00, 0b01, 0b10, 0b11)


def test_action_sets_follow_thesis_322():
    assert ACTIONS4.names == ("left", "right", "up", "down")
    assert ACTIONS4.deltas == ((0, -1), (0, 1), (-1, 0), (1, 0))
    # 8 actions clockwise from left
    assert ACTIONS8.deltas == ((0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1))
    assert ACTIONS4.bits == 2 and ACTIONS8.bits == 3
    with pytest.raises(UserError):
        action_set(5)


def test_slip_neighbours_are_perpendicular_for_4_and_adjacent_for_8():
    # up -> ccw left, cw right; left -> ccw down, cw up
    assert (ACTIONS4.ccw(2), ACTIONS4.cw(2)) == (0, 1)
    assert (ACTIONS4.ccw(0), ACTIONS4.cw(0)) == (3, 2)
    for c in range(4):
        for n in (ACTIONS4.ccw(c), ACTIONS4.cw(c)):
            d, e = ACTIONS4.deltas[c], ACTIONS4.deltas[n]
            assert d[0] * e[0] + d[1] * e[1] == 0  # perpendicular
    assert [ACTIONS8.ccw(c) for c in range(8)] == [7, 0, 1, 2, 3, 4, 5, 6]
    assert [ACTIONS8.cw(c) for c in range(8)] == [1, 2, 3, 4, 5, 6, 7, 0]


def test_gymnasium_remap():
    # Gymnasium columns: Left, Down, Right, Up -> ours Left, Right, Up, Down
    gym = np.array([[10.0, 11.0, 12.0, 13.0]])
    assert from_gymnasium(gym).tolist() == [[10.0, 12.0, 13.0, 11.0]]
    assert GYM_TO_OURS == (0, 2, 3, 1)


def test_xorshift32_first_outputs_seed_1():
    # Worked by hand (and Marsaglia 2003's published sequence for seed 1).
    x, out = 1, []
    for _ in range(3):
        x = xorshift32(x)
        out.append(x)
    assert out == [270369, 67634689, 2647435461]


@given(st.integers(1, 2**32 - 1))
def test_xorshift32_never_reaches_zero_and_matches_numpy(seed):
    x = np.uint32(seed)
    with np.errstate(over="ignore"):
        x ^= x << np.uint32(13)
        x ^= x >> np.uint32(17)
        x ^= x << np.uint32(5)
    assert xorshift32(seed) == int(x) != 0


def test_draws():
    assert explores(0x1234_0000, 1) and not explores(0x1234_0000, 0)
    assert not explores(0x0000_FFFF, 0xFFFF) and explores(0x0000_FFFE, 0xFFFF)
    assert random_action(0x0003_0000, 4) == 3 and random_action(0x0007_0000, 8) == 7
    assert random_action(0x0007_0000, 4) == 3
    assert slip_draw(0) == 0 and slip_draw(0xFFFF_FFFF) == 2
    # The slip bins are 1/3 each to within one part in 8192
    counts = np.bincount([slip_draw(v << 19) for v in range(8192)])
    assert counts.tolist() == [2731, 2731, 2730]


def test_builtin_maps():
    m = load_map("thesis4x4")
    assert m.letters() == ["STTT", "TOTO", "TTTO", "OTTE"] and m.start == (0, 0)
    m8 = load_map("frozenlake8x8")
    assert m8.rows == m8.cols == 8 and m8.tiles[7, 7] == Tile.E
    w = load_map("warehouse8x8")
    assert w.tiles[4, 7] == Tile.E and (4, 7) in reachable(w.tiles, w.start)
    for name in BUILTIN:
        g = load_map(name)
        assert any(g.tiles[c] == Tile.E for c in reachable(g.tiles, g.start))


def test_map_parsing_accepts_comments_blanks_synonyms_and_trailing_spaces():
    m = parse_map("# a map\n\nSFT  \nOHE\n")
    assert m.letters() == ["STT", "OOE"] and m.start == (0, 0)


@pytest.mark.parametrize("text,needle", [
    ("ST\nT", "line 2: row has 1 cells, expected 2"),
    ("SX\nTE", "line 1, column 2: unknown tile 'X'"),
    ("TT\nTE", "no start"),
    ("SS\nTE", "2 starts at (0,0), (0,1)"),
    ("ST\nTT", "no goal"),
    ("", "empty"),
    ("# only a comment\n\n", "empty"),
    ("S" + "T" * 256 + "\n" + "E" * 257, "the map is 2x257; at most 256x256"),
    ("S\n" + "T\n" * 255 + "E\n", "the map is 257x1; at most 256x256"),
])
def test_map_errors_name_the_line(text, needle):
    with pytest.raises(UserError, match="m.txt") as err:
        parse_map(text, "m.txt")
    assert needle in str(err.value)


def test_start_validation():
    with pytest.raises(UserError, match="obstacle"):
        parse_map("SO\nTE", start=(0, 1))
    with pytest.raises(UserError, match="outside"):
        parse_map("SO\nTE", start=(2, 0))
    with pytest.raises(UserError, match="goal"):
        parse_map("SO\nTE", start=(1, 1))
    assert parse_map("TO\nTE", start=(1, 0)).start == (1, 0)  # S optional with a start


@given(st.integers(1, 32), st.integers(1, 32), st.integers(0, 2**32 - 1))
def test_random_map_has_a_path(rows, cols, seed):
    if rows * cols < 2:
        return
    g = random_map(rows, cols, np.random.default_rng(seed))
    assert (g.rows, g.cols) == (rows, cols)
    assert np.count_nonzero(g.tiles == Tile.S) == 1
    assert any(g.tiles[c] == Tile.E for c in reachable(g.tiles, g.start))


def test_greedy_ties_take_lowest_code():
    assert greedy_actions([[1, 1, 1, 1], [0, 2, 2, 0], [0, 0, 0, 3]]).tolist() == [0, 1, 3]


def test_quantise_round_half_even_and_largest_f():
    q = quantise([0.5, -0.25], value_bits=4)  # fits F=3: 0.5*8=4 <= 7, -0.25*8=-2
    assert (q.frac_bits, q.ints.tolist(), q.saturated) == (3, [4, -2], 0)
    q = quantise([1.0], value_bits=4)  # 1.0 needs F<=2 (1*4=4<=7; F=3 gives 8 > 7)
    assert (q.frac_bits, q.ints.tolist()) == (2, [4])
    q = quantise([0.375, 0.125], value_bits=8, frac_bits=2)  # 1.5 -> 2, 0.5 -> 0 (half to even)
    assert q.ints.tolist() == [2, 0] and q.max_error == pytest.approx(0.125)
    q = quantise([100.0, -100.0], value_bits=4)  # nothing fits -> F=0, both saturate
    assert (q.frac_bits, q.ints.tolist(), q.saturated) == (0, [7, -8], 2)


def test_word_layout():
    assert pack_word(3, -1, 4) == 0b11_1111
    assert pack_word(2, 5, 14) == (2 << 14) | 5
    assert unpack_word(0b11_1111, 4) == (3, -1)
    assert unpack_word(pack_word(7, -300, 10), 10) == (7, -300)


def test_memmap_concatenates_row_and_column():
    mm = MemMap(5, 7)
    assert (mm.row_bits, mm.col_bits, mm.depth) == (3, 3, 64)
    assert mm.address(4, 6) == (4 << 3) | 6 and mm.cell(mm.address(4, 6)) == (4, 6)
    assert mm.cell(7) is None  # column 7 of row 0 does not exist
    assert MemMap(1, 1).depth == 4


def test_pack_thesis_table(tmp_path, thesis_q):
    grid = load_map("thesis4x4")
    image = pack(grid, thesis_q)
    assert image.word_bits == 16 and image.meta["frac_bits"] == 13
    # state 14 = (3, 2): Gymnasium's best column is Down (0.867...) -> our code 3
    a, v = unpack_word(image.policy[MemMap(4, 4).address(3, 2)], 14)
    assert a == 3 and v == round(0.86730397 * 2**13)
    assert image.meta["max_quant_error"] <= 2.0**-14
    # Hand-worked word for state 14: action 3, value round(0.86730397 * 8192) = 7105 = 0x1bc1.
    assert image.policy[MemMap(4, 4).address(3, 2)] == (3 << 14) | 0x1BC1 == 0xDBC1
    paths = write_image(image, tmp_path / "img")
    assert paths["policy.hex"].read_text().split()[14] == "dbc1"
    assert read_hex(paths["env.hex"]) == [int(Tile[c]) for row in grid.letters() for c in row]
    assert read_hex(paths["policy.hex"]) == image.policy
    assert all(len(line) == 4 for line in paths["policy.hex"].read_text().split())
