"""The runs of a fault campaign (docs/spec.md section 10.4) in ``amaranth.sim``: one simulation runs
every upset in turn; the word is flipped through the memory's ``data`` (``ctx.set``) at the start of
its cycle and restored after the run. The design under test is the normal design: no injection port.

:func:`runs_amaranth` takes the upsets as :class:`qaccel.backends.base.Upset` objects and returns, per
upset, ``(records, status)``: the records taken from the result stream (marks included) and the
``ecc_*`` outputs at ``done`` (``{"corrected", "detected", "error"}``, zeros without a code).
"""

from dataclasses import replace

from amaranth.lib import data

from qaccel.backends.amaranth.inference import build, run_job, run_simulation
from qaccel.backends.base import MEMORIES, zero_status


def flip_word(ctx, memory, address, flips):
    """XOR the stored word ``address`` of the ``lib.memory.Memory`` ``memory`` with ``flips`` from an
    ``amaranth.sim`` testbench (a word of a layout, such as a Q row of several entries, as its bits)."""
    row = memory.data[address]
    value = ctx.get(row)
    if isinstance(memory.shape, data.Layout):
        ctx.set(row, data.Const(memory.shape, value.as_value().value ^ flips))
    else:
        ctx.set(row, value ^ flips)


def runs_amaranth(image, start, run, upsets):
    """Every upset of ``upsets`` on one simulated accelerator (``run`` with each upset's seed)."""
    dut = build(image, run.episode_bits, run.step_bits, trace=False, arch=run.arch, ecc=run.ecc)
    out = []

    async def bench(ctx):
        for u in upsets:
            mem = None if u.memory is None else dut.instances[MEMORIES[u.memory]].memory

            def flip(ctx, cycle, u=u, mem=mem):
                if mem is not None and cycle == u.cycle:
                    flip_word(ctx, mem, u.address, u.flips)
            status = {}
            records, cycles = await run_job(ctx, dut, start, replace(run, seed=u.seed), status=status,
                                            before_cycle=flip)
            if mem is not None:
                if cycles <= u.cycle:
                    raise RuntimeError(f"upset at cycle {u.cycle} of a run of {cycles} cycles")
                flip_word(ctx, mem, u.address, u.flips)      # restore the word for the next run
            out.append((records, status or zero_status()))

    run_simulation(dut, bench)
    return out
