"""Running many independent tasks on a Dask cluster (dask.distributed).

:func:`run_tasks` ``(fn, args_list, scheduler=None, progress=True, label="tasks", workers=None,
on_result=None)`` calls ``fn(args)`` for every ``args`` of ``args_list`` and returns the results in
the order of ``args_list``, as a plain loop would; ``on_result(index, result)``, if given, is called
in the calling process as each task succeeds, in the order they finish (e.g. to write partial
results). :func:`run_here` has the same contract, in this process, one task after the other.
``fn`` must be a module-level (picklable) function of one argument, importable by the
workers (on a remote cluster: qaccel installed there too).

- ``scheduler=None``: a local cluster (one worker process per core, one thread each) is started
  for the call and closed after it.
- ``scheduler="tcp://host:8786"``: the tasks run on that running cluster; an address that cannot
  be reached within 10 s is a :class:`~qaccel.errors.UserError` naming ``--scheduler ADDRESS``.

Every task runs to its end even when another fails; then the first failing task, in the order of
``args_list``, is raised as :class:`TaskFailed`. The progress bar (tqdm, on stderr) counts the tasks
done; there is none with ``progress=False`` or within :func:`qaccel.tools.quiet`.
"""

import logging
import os
import sys
import traceback
from contextlib import contextmanager

from distributed import Client, LocalCluster, as_completed
from tqdm import tqdm

from qaccel.errors import UserError
from qaccel.tools import QUIET_ENV

#: How long a client waits for a scheduler given by ``--scheduler``.
CONNECT_TIMEOUT = "10s"

#: The longest repr of a task's arguments in a :class:`TaskFailed` message.
ARGS_REPR_MAX = 200


def shorten(text, limit=ARGS_REPR_MAX):
    """``text``, cut to ``limit`` characters with "..." in the middle if longer."""
    if len(text) <= limit:
        return text
    half = (limit - 3) // 2
    return text[:half] + "..." + text[-half:]


class TaskFailed(UserError):
    """A task raised. ``index`` its position in ``args_list``, ``args`` (also ``task_args``) its
    argument, ``error`` the exception.

    Exit status 1 (a run failed), or the error's own status if the task raised a
    :class:`~qaccel.errors.UserError` (bad input is still exit 2). ``args`` is the task's argument,
    not the exception's tuple of arguments (``str(err)`` is the message all the same).
    """

    exit_status = 1

    def __init__(self, index, args, error, label="tasks", where=None):
        self.index, self.task_args, self.error = index, args, error
        at = ""
        if isinstance(error, UserError):
            self.exit_status = error.exit_status
        elif where:
            at = f" (at {where})"
        super().__init__(f"{label}: task {index} ({shorten(repr(args))}) failed: "
                         f"{type(error).__name__}: {error}{at}")

    @property
    def args(self):
        """The failing task's argument (an element of ``args_list``)."""
        return self.task_args


class _NoComputeFailed(logging.Filter):
    """Drops a worker's "Compute Failed" report: :class:`TaskFailed` says it, without a traceback."""

    def filter(self, record):
        return not record.getMessage().startswith("Compute Failed")


def _quiet_worker():
    """Run on each local worker: its failed tasks are not logged (with their traceback) on our stderr."""
    logging.getLogger("distributed.worker").addFilter(_NoComputeFailed())


def _where(tb):
    """``file:line in function`` of the innermost frame of the traceback ``tb``, or None."""
    frames = traceback.extract_tb(tb)
    return f"{frames[-1].filename}:{frames[-1].lineno} in {frames[-1].name}" if frames else None


@contextmanager
def _quiet_logs(level=logging.WARNING):
    """Within the block, the ``distributed`` loggers of this process show nothing below ``level``."""
    logger = logging.getLogger("distributed")
    before = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(before)


@contextmanager
def open_client(scheduler=None, workers=None):
    """A :class:`distributed.Client`: to ``scheduler`` (an address), or to a new local cluster of
    ``workers`` (None: one per core) single-threaded worker processes, closed on leaving the block."""
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                          silence_logs=logging.WARNING) as cluster, Client(cluster) as client:
            client.run(_quiet_worker)
            yield client
        return
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, ValueError, TypeError) as err:   # a timeout is an OSError
        raise UserError(f"--scheduler {scheduler}: no Dask scheduler reachable there "
                        f"within {CONNECT_TIMEOUT} ({type(err).__name__}: {err})") from None
    with client:
        yield client


def _wait_all(client, fn, args_list, bar, on_result=None):
    """Submit one task per argument, wait for all of them (ticking ``bar``; ``on_result(index, result)``
    for each that succeeds, as it finishes). Returns the futures in order and ``{index: result}`` of
    the results already fetched for ``on_result``."""
    futures = client.map(fn, args_list, pure=False)
    index = {fut.key: i for i, fut in enumerate(futures)}
    got = {}
    for fut in as_completed(futures):
        bar.update(1)
        if on_result is not None and fut.status == "finished":
            i = index[fut.key]
            got[i] = fut.result()
            on_result(i, got[i])
    return futures, got


def run_tasks(fn, args_list, scheduler=None, progress=True, label="tasks", workers=None, on_result=None):
    """``[fn(a) for a in args_list]``, computed on a Dask cluster (see the module's docstring).

    ``scheduler`` None (a local cluster) or a scheduler address; ``progress`` a tqdm bar of the
    tasks done, titled ``label``; ``workers`` the local cluster's worker processes (None: one per
    core; never more than the tasks); ``on_result(index, result)`` called here as each task
    succeeds, in completion order (not for a failing task; an exception it raises propagates at
    once, the tasks still running abandoned). An empty ``args_list`` gives ``[]`` without any cluster.
    Raises :class:`TaskFailed` for the first failing task, after all the tasks ended.
    """
    args_list = list(args_list)
    if not args_list:
        return []
    show = progress and not os.environ.get(QUIET_ENV)
    workers = min(workers or os.cpu_count() or 1, len(args_list))
    with _quiet_logs(), open_client(scheduler, workers) as client, \
            tqdm(total=len(args_list), desc=label, unit="task", file=sys.stderr, disable=not show) as bar:
        futures, got = _wait_all(client, fn, args_list, bar, on_result)
        for i, fut in enumerate(futures):
            if fut.status == "error":
                raise TaskFailed(i, args_list[i], fut.exception(), label, _where(fut.traceback()))
            if fut.status != "finished":    # cancelled: the scheduler or its workers went away
                raise TaskFailed(i, args_list[i], RuntimeError(f"the cluster dropped it ({fut.status})"), label)
        rest = iter(client.gather([fut for i, fut in enumerate(futures) if i not in got]))
        return [got[i] if i in got else next(rest) for i in range(len(futures))]


def run_here(fn, args_list, progress=True, label="tasks", on_result=None):
    """:func:`run_tasks` in this process, one task after the other, without Dask: the same results,
    ``on_result`` calls (in order), progress bar and :class:`TaskFailed` (every task runs, then the
    first failure is raised). For a single worker, where a cluster would only add its start-up."""
    args_list = list(args_list)
    show = progress and not os.environ.get(QUIET_ENV)
    results, failed = [None] * len(args_list), None
    for i, args in enumerate(tqdm(args_list, desc=label, unit="task", file=sys.stderr, disable=not show)):
        try:
            results[i] = fn(args)
        except Exception as err:    # reported as TaskFailed once the others ran, as on a cluster
            failed = failed or TaskFailed(i, args, err, label, _where(err.__traceback__))
            continue
        if on_result is not None:
            on_result(i, results[i])
    if failed is not None:
        raise failed
    return results
