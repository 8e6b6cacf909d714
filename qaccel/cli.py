"""The ``qaccel`` command line (docs/spec.md section 8).

Each command lives in its own module under :mod:`qaccel.commands` with
``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``, and optionally
``FLAGS``, a dict from contract field names to the flags that set them (by
default field ``q_bits`` is flag ``--q-bits``). Any
:class:`~qaccel.errors.UserError` becomes a one-line message and exit status
2; a :class:`~qaccel.errors.FieldError` is first re-worded for its flag.
"""

import argparse
import importlib
import sys

from .errors import FieldError, UserError

COMMANDS = ("train", "learn", "pack", "sim", "verilog", "synth", "flow", "layout", "board", "faults", "paths",
            "study", "conveyor")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse already exits 2; name the program and the command
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser():
    parser = _Parser(prog="qaccel", description="Q-learning accelerator for robot path planning")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        mod = importlib.import_module(f"qaccel.commands.{name}")
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
        _mark_parsers(p)
    return parser


def _mark_parsers(p):
    """Give ``p`` and every nested subcommand's parser (``board build``, ...) its own ``_parser``."""
    p.set_defaults(_parser=p)
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                _mark_parsers(child)


def parse(parser, argv):
    """``argv`` parsed; an option the command does not know is the command's error (its usage, exit 2),
    not the top-level parser's."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        getattr(args, "_parser", parser).error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def main(argv=None):
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        parser.print_help()
        return 0
    args = parse(parser, argv)
    try:
        try:
            return args._run(args) or 0
        except FieldError as err:  # a contract field: name the flag that set it
            flags = getattr(importlib.import_module(f"qaccel.commands.{args.command}"), "FLAGS", {})
            raise err.for_flag(flags.get(err.field)) from None
    except UserError as err:
        print(f"qaccel {args.command}: error: {err}", file=sys.stderr)
        return err.exit_status
    except RuntimeError as err:  # a simulation that did not finish (time-out, missing records)
        print(f"qaccel {args.command}: failed: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("qaccel: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
