"""The amaranth backend: the gateware in amaranth.sim, for every kind of run."""
