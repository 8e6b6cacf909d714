"""The pictures of ``qaccel flow``, and their sections of ``report.md``.

:func:`flow_pictures` draws, into the flow's output folder: the policy map of
the flow's table (``q.policy.png`` beside ``q.npy``), and that table on the
accelerator (``pictures/q.*``: an episode ending on an obstacle, one reaching
the goal, the visits of the slippery run, the waveforms of those two episodes'
ends and their VCD). On thesis4x4 also the thesis Fig 3.9 table's policy map
and two episodes (``pictures/thesis_fig39.*``, the counterparts of the
thesis's Figs 3.9, 3.11 and 3.12; the waveforms and visits are the flow
table's only, to keep the flow's time down). :func:`add_learner` adds the on-chip learner's:
``learn.policy.png`` beside ``learn.npy`` and the wall-bump waveform
(``pictures/learner.*``). Paths in the returned :class:`FlowPictures` are
relative to the output folder, as ``report.md`` links them
(:mod:`qaccel.pictures.report_md` writes those sections).
"""

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .hardware import InferencePictures, inference_pictures
from .hazard import HazardPicture, learner_pictures
from .policy_map import PolicyMap, policy_map

#: Episodes of the hardware runs drawn from which the two episodes are picked (their VCD is this long at most).
PICK_WITHIN = 40
#: The heat map's run has at most this many steps (episodes x step limit), so that the pictures' time stays
#: a few seconds whatever ``--max-steps`` (amaranth.sim makes about 5,000 steps per second here).
STEP_BUDGET = 25000


@dataclass
class FlowPictures:
    """The flow's pictures (see the module docstring); ``seconds`` is the time spent on them."""

    table: PolicyMap
    hardware: InferencePictures
    thesis_table: PolicyMap | None = None
    thesis_hardware: InferencePictures | None = None
    learned_table: PolicyMap | None = None
    hazard: HazardPicture | None = None
    seconds: float = 0.0


def _relative(obj, outdir):
    """Make every ``path``/``vcd`` field of ``obj`` and the pictures inside it relative to ``outdir``."""
    if obj is None:
        return
    for name in ("path", "vcd"):
        value = getattr(obj, name, None)
        if value:
            setattr(obj, name, str(Path(value).relative_to(outdir)))
    for name in ("visits", "wave"):
        _relative(getattr(obj, name, None), outdir)
    for name in ("paths", "waves"):
        for item in (getattr(obj, name, None) or {}).values():
            _relative(item, outdir)


def flow_pictures(grid, q, image, run, outdir, table, thesis_q=None, trained=True):
    """The pictures of the flow's table ``q`` (``image`` its packed image) for ``run`` (the flow's
    slippery run; its first episodes only if it would take more than :data:`STEP_BUDGET` steps) and,
    if given, of the thesis Fig 3.9 table ``thesis_q`` for the same run. ``trained``: ``q`` is
    ``q.npy`` in ``outdir`` (its map goes beside it), else a given table."""
    t0 = time.perf_counter()
    episodes = min(run.episodes, max(PICK_WITHIN, STEP_BUDGET // run.max_steps))
    run = replace(run, episodes=episodes)
    outdir = Path(outdir)
    pics = outdir / "pictures"
    where = outdir / "q.policy.png" if trained else pics / "qtable.policy.png"
    pics.mkdir(parents=True, exist_ok=True)
    out = FlowPictures(
        table=policy_map(grid, q, where, f"policy map: {table}, {grid.name}"),
        hardware=inference_pictures(grid, q, run, pics, "q", table, image=image, pick_within=PICK_WITHIN))
    if thesis_q is not None:
        label = "thesis Fig 3.9 table"
        out.thesis_table = policy_map(grid, thesis_q, pics / "thesis_fig39.policy.png",
                                      f"policy map: the {label} (thesis4x4)")
        out.thesis_hardware = inference_pictures(grid, thesis_q, run, pics, "thesis_fig39", label,
                                                 pick_within=PICK_WITHIN, visits=False, waves=False)
    for item in (out.table, out.hardware, out.thesis_table, out.thesis_hardware):
        _relative(item, outdir)
    out.seconds = time.perf_counter() - t0
    return out


def add_learner(out, grid, learned_q, cfg, outdir, npy="learn.npy"):
    """Add the on-chip learner's pictures to ``out``: the policy map of ``learned_q`` (its integer
    table, drawn as q / 2^F beside ``npy``) and the wall-bump waveform of a short run of ``cfg``
    on from that table."""
    t0 = time.perf_counter()
    outdir = Path(outdir)
    stem = npy[:-4] if npy.endswith(".npy") else npy
    q = np.asarray(learned_q, dtype=np.float64) / 2.0 ** cfg.q_frac
    out.learned_table = policy_map(grid, q, outdir / f"{stem}.policy.png",
                                   f"policy map: the table learned on chip (q / 2^{cfg.q_frac}), {grid.name}")
    out.hazard = learner_pictures(grid, cfg, np.asarray(learned_q), outdir / "pictures", episodes=2)
    _relative(out.learned_table, outdir)
    _relative(out.hazard, outdir)
    out.seconds += time.perf_counter() - t0
    return out
