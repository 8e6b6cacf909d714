"""Pictures drawn from what the tools computed: the model's and the hardware's records, traces and VCDs.

Every drawing function writes one PNG and returns the data it drew (a small
dataclass), so a test can compare the picture's data with an independent run
of the model; no picture is checked pixel by pixel.

- :mod:`.canvas`: a matplotlib Figure on an Agg canvas, the grid with its tiles.
- :mod:`.policy_map`: a Q-table's greedy policy on its map (thesis Fig 3.9).
- :mod:`.episodes`: one episode's path with its slips, and the visitation
  heat map, from the accelerator's per-step trace (thesis Figs 3.11, 3.12).
- :mod:`.vcd`: a simulation's VCD read back, one value per clock cycle.
- :mod:`.waveform`: signals over clock cycles as a timing diagram (thesis Figs 3.15-3.17).
- :mod:`.hardware`: the runs behind those pictures (inference and learner, ``amaranth.sim``).
- :mod:`.sweep_plots`: the Table 3.1 sweep's area, Fmax and throughput against the number of states.
- :mod:`.report_md`: the flow report's picture sections.

matplotlib is imported inside the drawing functions (as in :mod:`sw.plots`), so
importing these modules costs nothing on the command line's start-up path.
"""
