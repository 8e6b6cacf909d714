"""Bad input never escapes as a traceback: fuzzing the map parser and the Q-table loader."""

import io

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from qaccel.errors import UserError
from qaccel.maps import load_map, parse_map
from qaccel.qtable import load_qtable

map_chars = st.sampled_from(list("STOEFHG#  \t\nXs.1"))


@settings(max_examples=400)
@given(st.one_of(st.text(map_chars, max_size=200), st.text(max_size=200)))
def test_map_parser_accepts_or_names_the_problem(text):
    try:
        g = parse_map(text, "fuzz.txt")
    except UserError as err:
        assert str(err).startswith("fuzz.txt: ")
        return
    assert 1 <= g.rows <= 32 and 1 <= g.cols <= 32
    assert g.tiles[g.start] in (0, 1)


@settings(max_examples=100)
@given(st.binary(max_size=300))
def test_map_file_bytes(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("m") / "map.txt"
    p.write_bytes(data)
    try:
        load_map(str(p))
    except UserError as err:
        assert str(p) in str(err)


def _npy_bytes(arr):
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)
    return buf.getvalue()


arrays = st.one_of(
    st.builds(lambda r, c, v: np.full((r, c), v), st.integers(0, 20), st.integers(0, 9),
              st.sampled_from([0.0, 1.5, np.nan, np.inf, -np.inf])),
    st.builds(lambda n: np.zeros(n), st.integers(0, 70)),
    st.builds(lambda n: np.zeros((16, 4, n)), st.integers(1, 3)),
    st.just(np.array([["a"] * 4] * 16)),
    st.just(np.zeros((16, 4), dtype=bool)),
    st.just(np.zeros((16, 4), dtype=complex)),
    st.just(np.array([None] * 64, dtype=object).reshape(16, 4)),
)


@settings(max_examples=150)
@given(st.one_of(arrays.map(_npy_bytes), st.binary(max_size=200)),
       st.sampled_from(["qaccel", "gymnasium"]))
def test_qtable_loader_accepts_or_names_the_file(tmp_path_factory, data, order):
    p = tmp_path_factory.mktemp("q") / "q.npy"
    p.write_bytes(data)
    try:
        q = load_qtable(str(p), 16, order)
    except UserError as err:
        assert str(p) in str(err)
        return
    assert q.shape in ((16, 4), (16, 8)) and np.all(np.isfinite(q))


def test_qtable_order_gymnasium_needs_4_columns(tmp_path):
    p = tmp_path / "q8.npy"
    np.save(p, np.zeros((16, 8)))
    with pytest.raises(UserError, match="4 columns"):
        load_qtable(str(p), 16, "gymnasium")


def test_unwritable_output_directory(tmp_path, capsys, thesis_q):
    from qaccel.cli import main
    q = tmp_path / "q.npy"
    np.save(q, thesis_q)
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a directory")
    status = main(["pack", "--map", "thesis4x4", "--qtable", str(q), "-o", str(blocker / "sub")])
    err = capsys.readouterr().err
    assert status == 2 and str(blocker / "sub") in err and "Traceback" not in err


def test_saturation_is_reported_never_hidden(tmp_path, capsys):
    import json
    from qaccel.cli import main
    q = tmp_path / "big.npy"
    np.save(q, np.full((16, 4), 1000.0))
    assert main(["pack", "--map", "thesis4x4", "--qtable", str(q), "-o", str(tmp_path / "o"),
                 "--value-bits", "4"]) == 0
    out = capsys.readouterr().out
    assert "16 row maxima saturated" in out
    assert json.loads((tmp_path / "o" / "image.json").read_text())["saturated_rows"] == 16
