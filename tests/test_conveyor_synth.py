"""The conveyor accelerator's synthesis (``qaccel conveyor --synth``, qaccel/flow/conveyor.py) and the text of a
learned catch (qaccel/pictures/conveyor_text.py, ``catch.txt``): docs/spec.md 13.7."""

import json
import re

import numpy as np
import pytest

from qaccel.cli import main
from qaccel.commands.conveyor import learned_catch
from qaccel.errors import UserError
from qaccel.flow.conveyor import MAX_SYNTH_TABLE_BITS, check_synth_size, table_bits
from qaccel.pictures.conveyor_text import catch_text, text_frame, text_strip
from qaccel.report.metrics import METRICS
from sw.conveyor import ConveyorConfig, learn_conveyor
from sw.conveyor_env import greedy_episode

UP, DOWN = 2, 3     # docs/spec.md section 3 action codes


def small():
    """5 rows x 4 columns, an obstacle at (1, 2): the part starts at (0, 0), the arm at (4, 0)."""
    return ConveyorConfig.make(rows=5, cols=4, obstacles=((1, 2),))


#: A catch on small() with the worker at (0, 3): the arm goes up and the part down, they meet in row 2.
STATES = [((4, 0), (0, 0), (0, 3), 0), ((3, 0), (1, 0), (0, 3), 1), ((2, 0), (2, 0), (0, 3), 2)]

#: Its text, worked by hand.
CATCH = """\
a title
worker at row 0, column 3: caught after 2 moves

move 0   move 1   move 2
P..W     ...W     ...W
..#.     P.#.     ..#.
....     ....     *...
....     A...     ....
A...     ....     ....
(. free, # obstacle, W worker, P part, A arm, * caught)
"""


def test_a_hand_made_catch_as_text():
    assert catch_text(small(), STATES, "caught", "a title") == CATCH


def test_a_greedy_episode_of_hand_made_tables_is_that_catch():
    c = small()
    q_arm, q_part = np.zeros((c.arm_states, 4)), np.zeros((c.part_states, 4))
    q_arm[:, UP], q_part[:, DOWN] = 1, 1
    states, outcome = greedy_episode(c, q_arm, q_part, worker=(0, 3))
    assert (states, outcome) == (STATES, "caught")
    assert catch_text(c, states, outcome, "a title") == CATCH


def test_the_catch_shown_is_the_shortest_over_the_seeds_tables():
    c = small()
    never = np.zeros((c.arm_states, 4)), np.zeros((c.part_states, 4))   # both bump left: out of moves
    up_down = np.zeros((c.arm_states, 4)), np.zeros((c.part_states, 4))
    up_down[0][:, UP], up_down[1][:, DOWN] = 1, 1
    i, outcome, states = learned_catch(c, [never, up_down, up_down], None)
    assert (i, outcome) == (1, "caught") and [(a, p, m) for a, p, _, m in states] == [
        (a, p, m) for a, p, _, m in STATES]
    i, outcome, states = learned_catch(c, [never], None)
    assert (i, outcome, len(states)) == (0, "out of moves", c.max_moves + 1)


def test_frames_wrap_into_bands_and_agents_hide_the_worker():
    c = small()
    assert text_frame(c, (0, 3), (1, 0), (0, 3)) == ["...A", "P.#.", "....", "....", "...."]
    assert text_frame(c, None, (0, 3), (0, 3))[0] == "...P"
    assert text_strip(c, STATES, per_line=2) == (
        "move 0   move 1\nP..W     ...W\n..#.     P.#.\n....     ....\n....     A...\nA...     ....\n\n"
        "move 2\n...W\n..#.\n*...\n....\n....\n")
    with pytest.raises(ValueError, match="per_line 0"):
        text_strip(c, STATES, per_line=0)


def test_the_size_limit_names_view():
    assert table_bits(ConveyorConfig.make(view=2)) == (25 + 625) * 4 * 16 == MAX_SYNTH_TABLE_BITS
    check_synth_size(ConveyorConfig.make(view=2))            # the largest the flow synthesises
    for view, what in ((None, "no --view"), (3, "--view 3")):
        with pytest.raises(UserError, match=what) as err:
            check_synth_size(ConveyorConfig.make(view=view))
        assert f"{MAX_SYNTH_TABLE_BITS:,}" in str(err.value)


@pytest.mark.parametrize("argv, text", [
    ([], "--synth with no --view (the full offsets): the two tables are 361 + 130,321 rows"),
    (["--view", "3"], "--synth with --view 3: the two tables are 49 + 2,401 rows x 4 x 16 bits = 156,800 bits"),
])
def test_cli_refuses_tables_too_big_before_the_run(argv, text, tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["conveyor", "-o", str(out), "--synth", "--episodes", "2", "--seeds", "1"] + argv) == 2
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err and not out.exists()


def test_cli_liberty_only_with_synth(tmp_path, capsys):
    assert main(["conveyor", "-o", str(tmp_path / "c"), "--liberty", "x.lib", "--episodes", "2"]) == 2
    assert "--liberty x.lib: only with --synth" in capsys.readouterr().err


def test_cli_synth_of_a_tiny_grid(tmp_path, capsys):
    """The command on a 3 x 1 grid (3 arm rows, 9 part rows: 768 table bits), accelerator run on Verilator:
    metrics.json against report.json, the tables among the flip-flops, catch.txt that of the run's tables."""
    out = tmp_path / "c"
    argv = ["conveyor", "-o", str(out), "--rows", "3", "--cols", "1", "--view", "1", "--episodes", "30",
            "--seeds", "1", "--backend", "verilator", "--synth"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    rep = json.loads((out / "synth" / "report.json").read_text())
    m = json.loads((out / "synth" / "metrics.json").read_text())
    asic, fmax = rep["asic"], rep["timing"]["fmax_mhz"]
    assert set(m) - {"units", "tools"} <= set(METRICS)
    assert m["qaccel__conveyor__instance__area"] == m["design__instance__area"] == asic["total_um2"]
    assert m["qaccel__conveyor__flip_flop__count"] == asic["total_flip_flops"] >= (3 + 9) * 4 * 16
    assert m["qaccel__conveyor__fmax__mhz"] == fmax > 0 and m["qaccel__conveyor__view"] == 1
    assert m["qaccel__conveyor__table__bits"] == 768 and m["qaccel__conveyor__cycles_per_step"] == 3
    assert m["qaccel__conveyor__steps_per_second"] == pytest.approx(fmax * 1e6 / 3)
    assert "qaccel__steps_per_cycle" not in m and "qaccel__learn__fmax__mhz" not in m
    assert rep["design"]["name"] == "conveyor_top" and (out / "synth" / "report.md").read_text().startswith(
        "# qaccel conveyor --synth: conveyor 3x1")
    assert f"{asic['total_flip_flops']:,} flip-flops" in printed and f"Fmax {fmax:.1f} MHz" in printed
    cycles = json.loads((out / "curve.json").read_text())["cycles"][0]
    assert f"{cycles:,} cycles = {cycles / fmax:,.0f} us a seed" in printed
    title, text = (out / "catch.txt").read_text().split("\n", 1)
    worker = tuple(int(v) for v in re.match(r"worker at row (\d+), column (\d+)", text).groups())
    c = ConveyorConfig.make(rows=3, cols=1, view=1, episodes=30, seed=1)
    run = learn_conveyor(c)
    tables = run.q_arm / 2.0 ** c.arm.q_frac, run.q_part / 2.0 ** c.arm.q_frac
    assert text == catch_text(c, *greedy_episode(c, *tables, worker=worker))
    assert "3x1" in title and len(title) <= 100
