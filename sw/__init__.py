"""Software half: grid-world environments, trainers, and the reference model (the oracle)."""
