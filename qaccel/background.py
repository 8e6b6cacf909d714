"""A function in a separate Python process: :class:`Background` (and :func:`run_job`, its child side)."""

import pickle
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


class Background:
    """``fn(*args, **kwargs)`` in a separate Python process: the learners' syntheses (mostly Yosys
    and ABC, minutes) while the flow's simulations run, and the model runs of a long eight-learner
    job shared among the cores. ``fn`` and its
    arguments are pickled into a temporary folder, the child (``python -c``, so no ``__main__``
    guard is needed anywhere) pickles the result or the exception back; ``result()`` waits and
    returns it or raises it."""

    def __init__(self, fn, *args, **kwargs):
        self._dir = Path(tempfile.mkdtemp(prefix="qaccel-background-"))
        (self._dir / "job.pickle").write_bytes(pickle.dumps((fn, args, kwargs)))
        self._proc = subprocess.Popen([sys.executable, "-c", "import sys, qaccel.background as m; "
                                       "m.run_job(sys.argv[1])", str(self._dir)])

    def result(self):
        try:
            status = self._proc.wait()
            out = self._dir / "result.pickle"
            if not out.exists():
                raise RuntimeError(f"the background job ended with status {status} and no result")
            ok, value = pickle.loads(out.read_bytes())
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)
        if not ok:
            raise value
        return value

    def cancel(self):
        if self._proc.poll() is None:
            self._proc.terminate()
            self._proc.wait()
        shutil.rmtree(self._dir, ignore_errors=True)


def run_job(folder):
    """The child side of :class:`Background`."""
    folder = Path(folder)
    fn, args, kwargs = pickle.loads((folder / "job.pickle").read_bytes())
    try:
        out = (True, fn(*args, **kwargs))
    except Exception as err:  # handed to the parent, which raises it
        out = (False, err)
    (folder / "result.pickle").write_bytes(pickle.dumps(out))
