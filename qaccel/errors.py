"""The one exception type for bad user input.

Anything the user gave that is wrong (a file, a line of a map, a command-line
field) raises :class:`UserError`; the CLI prints its message and exits with
status 2, never with a traceback.
"""


class UserError(Exception):
    """Bad input from the user. ``str(err)`` names the file, line or field and what was expected."""

    exit_status = 2
