"""``qaccel flow --sweep`` on the executor (qaccel.runs.executor): the configurations as tasks on a local
Dask cluster or on a running one (``--scheduler``: a `dask scheduler` and a `dask worker` started as
processes, the fixture of tests/test_executor.py) give sweep.json and sweep.md as one after the other in
this process; a configuration that fails is named, the others still finish and their rows are in
sweep.json; a layout runs inside a worker, and a configuration above the cell limit is skipped with the
reason; ``--scheduler`` without ``--sweep`` and beside ``--jobs`` is refused (exit 2). No tool is
skipped when missing (as in CI)."""

import json

import pytest

from qaccel.cli import main
from qaccel.flow.sweep import run_sweep
from qaccel.runs.executor import TaskFailed

from test_executor import cluster  # noqa: F401 (a fixture)

THESIS = (("thesis", 1),)


def outputs(folder):
    """sweep.json's rows and sweep.md's text of a sweep into ``folder``."""
    return json.loads((folder / "sweep.json").read_text()), (folder / "sweep.md").read_text()


@pytest.fixture(scope="module")
def in_order(tmp_path_factory):
    """The 2x2 / 4-action sweep of both one-agent tops, one after the other in this process."""
    out = tmp_path_factory.mktemp("sweep") / "one"
    run_sweep(out, configs=[(2, 2, 4)], fpga=(), tops=(("thesis", 1), ("pipelined", 1)), jobs=1)
    return outputs(out)


def test_local_cluster_equals_in_order(tmp_path, in_order):
    run_sweep(tmp_path, configs=[(2, 2, 4)], fpga=(), tops=(("thesis", 1), ("pipelined", 1)), jobs=2)
    rows, md = outputs(tmp_path)
    assert (rows, md) == in_order
    assert [(r["arch"], r["verilog_equals_model"]) for r in rows] == [("thesis", True), ("pipelined", True)]
    assert json.loads((tmp_path / "2x2_4_pipelined" / "metrics.json").read_text())["synth__flip_flop__count"] == \
        rows[1]["flip_flops"]      # the worker wrote each configuration's files where the loop does


def test_a_running_cluster_equals_in_order(cluster, tmp_path, in_order):  # noqa: F811
    run_sweep(tmp_path, configs=[(2, 2, 4)], fpga=(), tops=(("thesis", 1), ("pipelined", 1)), scheduler=cluster)
    assert outputs(tmp_path) == in_order


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failing_configuration_is_named_and_the_others_finish(tmp_path, in_order, jobs):
    with pytest.raises(TaskFailed) as err:     # 5 actions: the accelerator has 4 or 8
        run_sweep(tmp_path, configs=[(2, 2, 5), (2, 2, 4)], fpga=(), tops=THESIS, jobs=jobs)
    e = err.value
    assert e.index == 0 and e.exit_status == 2 and "expected 4 or 8, got 5" in str(e)
    assert str(e).startswith("sweep: task 0 (('2x2_5', (2, 2, 5, ")    # the configuration's name first
    assert json.loads((tmp_path / "sweep.json").read_text()) == in_order[0][:1]   # the 2x2/4 thesis row
    assert not (tmp_path / "sweep.md").exists()


def test_layout_runs_inside_a_worker_and_skips_large_configurations(tmp_path):
    """A Dask worker is a daemonic process: the layout tools (GrayWolf, qrouter, Magic, Netgen) are
    subprocesses, which it may start. A configuration within the cell limit is placed, routed and checked
    (DRC and LVS clean, a post-route Fmax no more than 2 % above the pre-route one); one above it is
    skipped with the reason, in sweep.json and sweep.md."""
    limit = 1200    # the 2x2 thesis top has about 1,000 cells, the 4x4 about 1,400 (checked below)
    run_sweep(tmp_path, configs=[(2, 2, 4), (4, 4, 4)], fpga=(), tops=THESIS, layout=True, jobs=2,
              layout_max_cells=limit)
    (small, big), md = outputs(tmp_path)
    assert small["cells"] <= limit < big["cells"]
    lay = small["layout"]
    assert lay["problems"] == [] and lay["magic__drc_error__count"] == 0 and lay["design__lvs_error__count"] == 0
    assert 0 < lay["qaccel__route__fmax__mhz"] <= 1.02 * small["fmax_mhz"]
    assert json.loads((tmp_path / "2x2_4" / "metrics.json").read_text())["qaccel__route__fmax__mhz"] == \
        lay["qaccel__route__fmax__mhz"]
    assert big["layout"] == {"skipped": f"{big['cells']:,} cells, above the layout limit of {limit:,} "
                                        "(place and route would take over an hour; --layout-max-cells raises it)"}
    assert not (tmp_path / "4x4_4" / "layout").exists()
    assert "## Place and route" in md and f"skipped: {big['cells']:,} cells" in md


def test_scheduler_flag_checks(capsys, tmp_path):
    for argv, says in ((["--scheduler", "tcp://127.0.0.1:1"], "--scheduler: only with --sweep"),
                       (["--sweep", "--jobs", "2", "--scheduler", "tcp://127.0.0.1:1"], "--jobs 2: not with --scheduler")):
        capsys.readouterr()
        assert main(["flow", *argv, "-o", str(tmp_path)]) == 2, argv
        assert says in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
