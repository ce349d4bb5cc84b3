"""The ``facevalue`` command line: the parser of every command
(tui/commands/, one module each) and ``main``.

Each command imports what it needs only when it runs, so ``--help`` is
instant and a headless command never loads Textual.
"""

from __future__ import annotations

import argparse
import sys

from ..engine import __version__
from .commands import bench, face, pilot, replay, report, run, study, sweep
from .console import CommandError, os_error

#: In the order ``--help`` lists them (study adds ``sessions`` too; face,
#: ``landmarks`` and ``models``).
COMMANDS = (run, pilot, report, replay, study, sweep, face, bench)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="facevalue",
        description="Teach a machine with your face. An agent works at a grip-selection task; "
        "you press a key when it does something you do not want, and it learns, from your "
        "facial landmarks, to predict those presses and correct itself before you press.",
    )
    parser.add_argument("--version", action="version", version=f"facevalue {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    for command in COMMANDS:
        command.add(sub)
    return parser


def parse(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.Namespace:
    """``parser.parse_args``, but an unknown option is named by the command it
    was given to (argparse would blame the top level, or ask for a COMMAND)."""
    (commands,) = [a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not any(a in commands for a in argv) and not {"-h", "--help", "--version"} & set(argv):
        unknown = [a for a in argv if a.startswith("-")]
        if unknown:
            parser.error(f"unrecognized arguments: {' '.join(unknown)} (expected a COMMAND first: "
                         f"{', '.join(commands)})")
    args, extra = parser.parse_known_args(argv)
    if extra:
        commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parse(parser, sys.argv[1:] if argv is None else list(argv))
    try:
        return args.handler(args) or 0
    except CommandError as error:
        print(f"facevalue: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a path the system refused (too long, unreadable): one line, not a traceback
        print(f"facevalue: {os_error(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("facevalue: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
