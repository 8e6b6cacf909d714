"""The one-record output register both tops stream their episode records from (docs/spec.md section 5.1)."""


def drive_record_register(m, results, load, episode, last_tile, steps, reward, mark=None):
    """Add to module ``m`` the output register of the ``results`` stream (``lib.stream``, payload
    :func:`qaccel.record.layout`): with ``load`` set it takes the record (``valid`` 1 from the next
    cycle); otherwise a record taken (``ready``) empties it. ``valid`` and ``payload`` are registers,
    independent of ``ready``; the caller must not ``load`` while it is full and not taken. ``mark``
    is the ``ecc_error`` field of a design with a memory code (docs/spec.md section 10.2)."""
    # valid as one expression of four signals (one LUT4 on an iCE40), not an If/Elif enable chain
    m.d.sync += results.valid.eq(load | (results.valid & ~results.ready))
    with m.If(load):
        m.d.sync += [
            results.payload.episode.eq(episode),
            results.payload.last_tile.eq(last_tile),
            results.payload.steps.eq(steps),
            results.payload.reward.eq(reward),
        ]
        if mark is not None:
            m.d.sync += results.payload.ecc_error.eq(mark)
