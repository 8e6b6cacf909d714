"""The thesis blocks (section 3.5.1): memories, counters, comparators, the coordinate unit, the PRNG and the dynamic policy, and the small blocks they share."""
