"""The ``--scheduler ADDRESS`` option of the commands that run many tasks (qaccel.runs.executor)."""

SCHEDULER_HELP = "a running Dask scheduler (tcp://host:8786); default: a local cluster, one worker process per core"


def add_scheduler(p):
    """Add ``--scheduler ADDRESS`` (``args.scheduler``, default None: a local cluster) to the parser ``p``."""
    p.add_argument("--scheduler", metavar="ADDRESS", default=None, help=SCHEDULER_HELP)
    return p
