"""The maps the tools know by name (``--map NAME``, docs/spec.md section 2)."""

BUILTIN = {
    # Gymnasium FrozenLake 4x4: the thesis Figure 3.8 environment.
    "thesis4x4": ("SFFF", "FHFH", "FFFH", "HFFG"),
    # Gymnasium FrozenLake 8x8.
    "frozenlake8x8": ("SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF",
                      "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"),
    # The pick-and-place warehouse robot article's e-commerce warehouse: 8x8, packaging area (goal)
    # E8 at (4, 7), racks (the article's red cells, -20, ending the episode) as obstacles, the
    # article's example start D4 = (3, 3). The article gives only a drawing; this rack layout is
    # our reconstruction of it.
    "warehouse8x8": ("TTTTTTTT", "TOOTOOTT", "TOOTOOTT", "TTTSTTTT",
                     "TOOTOOTE", "TOOTOOTT", "TTTTTTTT", "OOTTTOOO"),
    # An indoor map in the style of the indoor-navigation report: an 11x11 grid, (0, 0) to
    # (10, 10), three rooms and a corridor divided by walls with doors, the goal in the far
    # corner (10, 10); rewards -1 a step, -5 a blocked move, +1000 the goal (--rewards indoor).
    "indoor11x11": ("STTTTTTTTTT", "TWWWTTTWWWT", "TTTWTTTWTTT", "TTTWTTTWTTT",
                    "TTTTTTTTTTT", "WWTWWWWWTWW", "TTTTTTTTTTT", "TWWWWTWWWWT",
                    "TTTTWTWTTTT", "TTTTWTWTTTT", "TTTTTTTTTTE"),
}
