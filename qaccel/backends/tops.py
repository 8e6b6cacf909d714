"""The inference top of a run on a hardware backend (docs/spec.md sections 4.2, 4.3 and 11): whether
it runs the map and the run, how it is built, and the cell the host puts on its start inputs.

A top states what it runs beyond sections 4-10 in a ``FEATURES`` class attribute of its own
(:func:`gateware.tops.thesis.top_features`): ``"walls"`` (it is built with ``walls=True`` for an
image whose ``tile_bits`` is 3) and ``"random_starts"`` (``random_starts=True``: an input
``random_starts``). :func:`check_top` refuses, before anything runs, a run its top cannot do.
"""

from gateware import top_class
from gateware.tops.thesis import top_features

from qaccel.backends.base import FEATURES
from qaccel.errors import UserError
from qaccel.tiles import WALL_TILE_BITS

#: What the hardware backends' inference and ``paths`` runs do of docs/spec.md section 11 (their
#: :attr:`~qaccel.backends.base.Backend.features` for those kinds), on the tops that do it:
#: :func:`check_top` refuses the rest (the pipelined top until it states them).
INFERENCE_FEATURES = {"inference": frozenset({"walls", "random_starts"}), "paths": frozenset({"walls"})}


def asked(walls, random_starts):
    """The features of docs/spec.md section 11 a design needs: a subset of ``{"walls", "random_starts"}``."""
    return {f for f, on in (("walls", walls), ("random_starts", random_starts)) if on}


def check_top(arch, agents, walls, random_starts=False):
    """:class:`~qaccel.errors.UserError` (exit 2) when the inference top of ``arch`` with ``agents``
    agents (:func:`gateware.top_class`) lacks walls (``walls``: the map has them) or exploring starts."""
    missing = asked(walls, random_starts) - top_features(top_class(arch, agents))
    if missing:
        flags = f"--arch {arch}" + (f" --agents {agents}" if agents != 1 else "")
        raise UserError(f"{flags}: this inference top does not run {' or '.join(FEATURES[f] for f in sorted(missing))} "
                        f"yet (docs/spec.md section 11); use --arch thesis")


def top_options(image, run):
    """Keyword arguments of ``top_class(...).from_image`` for ``run`` (a RunConfig) beyond the counter
    widths, after :func:`check_top`: the memory code and, with exploring starts, ``random_starts``
    (walls come from ``image.tile_bits``). Empty for a run of sections 4-10, so its design is as before."""
    random_starts = run.starts == "random"
    check_top(run.arch, run.agents, image.tile_bits == WALL_TILE_BITS, random_starts)
    options = {} if run.ecc == "none" else {"ecc": run.ecc}
    if random_starts:
        options["random_starts"] = True
    return options


def run_start(grid, image, run):
    """The cell on ``start_a``/``start_b``: ``grid.start``, or with exploring starts (``run.starts`` random)
    the fallback cell, the first free cell in state order (``image.meta["first_free"]``, section 11.2)."""
    if getattr(run, "starts", "fixed") == "random":
        return tuple(image.meta.get("first_free", grid.first_free()))
    return grid.start
