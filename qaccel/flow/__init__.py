"""qaccel flow: the whole pipeline on one map and its parts (learning, the eight learners, memory codes, the sweep, formal proofs)."""
