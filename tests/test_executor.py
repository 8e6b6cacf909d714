"""qaccel.runs.executor.run_tasks on dask.distributed: a local cluster and a real one (a `dask scheduler`
and a `dask worker` started as processes) give the results of a plain loop, in order; a failing task
lets the others finish and is named; an unreachable scheduler is a UserError (exit 2)."""

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from distributed import Client

import executor_tasks as tasks

from qaccel.commands.scheduler import add_scheduler
from qaccel.errors import UserError
from qaccel.runs.executor import TaskFailed, run_here, run_tasks, shorten
from qaccel import tools

ROOT = Path(__file__).resolve().parents[1]
SEEDS = [1, 12345]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_empty_list_starts_no_cluster():
    assert run_tasks(tasks.square, [], scheduler="tcp://127.0.0.1:1") == []


def test_local_cluster_equals_a_plain_loop(capsys):
    xs = [3, 1, 4, 1, 5, 9, 2, 6]
    assert run_tasks(tasks.square, xs, workers=2, label="squares") == [x * x for x in xs]
    assert "squares" in capsys.readouterr().err          # the bar, on stderr
    learned = run_tasks(tasks.learn_tiny, SEEDS, progress=False)
    assert learned == [tasks.learn_tiny(s) for s in SEEDS]
    assert learned[0] != learned[1]                     # the seeds matter: the order is checked


def test_quiet_shows_no_bar(capsys):
    with tools.quiet():
        assert run_tasks(tasks.square, [2, 3], workers=1, label="squares") == [4, 9]
    assert "squares" not in capsys.readouterr().err


def test_a_failing_task_lets_the_others_finish(tmp_path, capfd):
    args = [(str(tmp_path), i, 2) for i in range(5)]
    with pytest.raises(TaskFailed) as err:
        run_tasks(tasks.write_or_fail, args, workers=2, progress=False, label="sweep")
    e = err.value
    assert (e.index, e.args, type(e.error)) == (2, args[2], ValueError)
    assert e.exit_status == 1 and isinstance(e, UserError)
    assert "sweep: task 2" in str(e) and "the bad one" in str(e) and repr(args[2]) in str(e)
    assert "executor_tasks.py:" in str(e) and "in write_or_fail" in str(e)
    assert "Traceback" not in capfd.readouterr().err    # the workers do not log it on our stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0.done", "1.done", "3.done", "4.done"]


def test_on_result_is_called_as_each_task_finishes(tmp_path):
    """Task 1 waits for a file that on_result writes when task 0's result arrives: it can finish only
    if on_result is called as tasks finish (here, in this process), not after they all have."""
    seen = []

    def on_result(i, result):
        seen.append((i, result))
        if i == 0:
            (tmp_path / "go").write_text("")

    args = [(str(tmp_path), 0, None), (str(tmp_path), 1, "go")]
    assert run_tasks(tasks.wait_for_file, args, workers=2, progress=False, on_result=on_result) == [0, 1]
    assert seen == [(0, 0), (1, 1)]


def test_on_result_skips_a_failing_task_and_the_rest_still_return(tmp_path):
    seen = {}
    args = [(str(tmp_path), i, 1) for i in range(4)]
    with pytest.raises(TaskFailed) as err:
        run_tasks(tasks.write_or_fail, args, workers=2, progress=False, on_result=seen.__setitem__)
    assert err.value.index == 1 and seen == {0: 0, 2: 2, 3: 3}
    xs = [5, 2, 7]
    got = []
    assert run_tasks(tasks.square, xs, workers=2, progress=False,
                     on_result=lambda i, r: got.append((i, r))) == [25, 4, 49]
    assert sorted(got) == [(0, 25), (1, 4), (2, 49)]


def test_run_here_keeps_the_contract_in_process(tmp_path, capsys):
    xs = [3, 1, 4]
    seen = []
    assert run_here(tasks.square, xs, label="squares", on_result=lambda i, r: seen.append((i, r))) == [9, 1, 16]
    assert seen == [(0, 9), (1, 1), (2, 16)] and "squares" in capsys.readouterr().err
    args = [(str(tmp_path), i, 1) for i in range(3)]
    with pytest.raises(TaskFailed) as err:
        run_here(tasks.write_or_fail, args, progress=False, label="sweep", on_result=lambda i, r: seen.append(i))
    e = err.value
    assert (e.index, e.args, type(e.error), e.exit_status) == (1, args[1], ValueError, 1)
    assert "sweep: task 1" in str(e) and "executor_tasks.py:" in str(e) and "in write_or_fail" in str(e)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0.done", "2.done"] and seen[-2:] == [0, 2]


def test_a_task_raising_bad_input_keeps_exit_2():
    assert TaskFailed(0, "x", UserError("map m.txt: bad")).exit_status == 2


def test_long_arguments_are_shortened():
    text = shorten("a" * 1000)
    assert len(text) <= 200 and "..." in text


def test_unreachable_scheduler_is_a_user_error():
    address = f"tcp://127.0.0.1:{free_port()}"
    t0 = time.monotonic()
    with pytest.raises(UserError) as err:
        run_tasks(tasks.square, [1], scheduler=address)
    assert time.monotonic() - t0 < 15
    assert not isinstance(err.value, TaskFailed) and err.value.exit_status == 2
    assert f"--scheduler {address}" in str(err.value)


def test_add_scheduler():
    p = add_scheduler(argparse.ArgumentParser())
    assert p.parse_args([]).scheduler is None
    assert p.parse_args(["--scheduler", "tcp://h:8786"]).scheduler == "tcp://h:8786"


@pytest.fixture
def cluster(tmp_path):
    """A `dask scheduler` and one `dask worker` (one process, one thread) as subprocesses: the address."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests"),
                                                      os.environ.get("PYTHONPATH", "")]))
    info = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                       "--port", "0", "--no-dashboard", "--scheduler-file", str(info)],
                                      env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                       str(info), "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                      env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not info.exists() or not info.read_text().strip():
            assert time.monotonic() < deadline and all(p.poll() is None for p in procs)
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):        # the worker first: it then need not wait for its scheduler
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_a_real_cluster_equals_the_local_run(cluster, tmp_path):
    xs = list(range(10))
    assert run_tasks(tasks.square, xs, scheduler=cluster, progress=False) == [x * x for x in xs]
    seen = {}
    assert run_tasks(tasks.square, xs, scheduler=cluster, on_result=seen.__setitem__) == [x * x for x in xs]
    assert seen == {x: x * x for x in xs}
    assert run_tasks(tasks.learn_tiny, SEEDS, scheduler=cluster) == [tasks.learn_tiny(s) for s in SEEDS]
    with pytest.raises(TaskFailed) as err:
        run_tasks(tasks.write_or_fail, [(str(tmp_path), i, 0) for i in range(3)], scheduler=cluster)
    assert err.value.index == 0 and sorted(p.name for p in tmp_path.glob("*.done")) == ["1.done", "2.done"]
