"""The one registry of simulator backends: :data:`BACKENDS`, and :func:`backend` and :func:`names` to
pick them by the kind of run (:data:`qaccel.backends.base.KINDS`)."""

from qaccel.backends.amaranth.backend import AmaranthBackend
from qaccel.backends.iverilog.backend import GateBackend, IverilogBackend
from qaccel.backends.model import ModelBackend
from qaccel.backends.verilator.backend import VerilatorBackend
from qaccel.errors import UserError

#: ``--backend`` name -> :class:`qaccel.backends.base.Backend`, in the order the CLI lists them.
BACKENDS = {b.name: b for b in (ModelBackend(), AmaranthBackend(), IverilogBackend(), GateBackend(),
                                VerilatorBackend())}


def names(kind):
    """The names of the backends that run ``kind``, in :data:`BACKENDS` order."""
    return tuple(name for name, b in BACKENDS.items() if b.serves(kind))


def backend(name, kind, flag="--backend", context=""):
    """The backend ``name`` for ``kind``; :class:`~qaccel.errors.UserError` naming the choices when it
    does not exist or does not run ``kind`` (``context``, e.g. ``" with --agents 8"``, ends the flag)."""
    b = BACKENDS.get(name)
    if b is None or not b.serves(kind):
        raise UserError(f"{flag} {name}{context}: expected one of {', '.join(names(kind))}")
    return b
