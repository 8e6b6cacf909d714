"""One module per ``qaccel`` command: ``HELP``, ``add_arguments(parser)``, ``run(args)``."""
