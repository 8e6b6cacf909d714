"""qaccel: a Q-learning accelerator for robot path planning.

The ``qaccel`` package holds the contract shared by the software half (``sw``)
and the gateware half (``gateware``) -- tile codes, action sets, the policy word
layout, the PRNG, map parsing -- and the flow modules that join them (CLI,
pack, simulate, verilog, synth, report).
"""

__version__ = "0.1.0"
