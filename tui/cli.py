"""The ``facevalue`` command line: the parser of the command given
(tui/commands/, one module each) and ``main``.

Only the given command's module is read (the others are listed by name),
and each command imports what it needs only when it runs, so ``--help`` is
instant and a headless command never loads Textual.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..engine import __version__
from .commands import COMMANDS
from .console import CommandError, check_counts, os_error, stdout_gone, stopping_signals


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser for ``argv``: in full for the command it names (every
    command with ``argv`` None), the others by name and line."""
    parser = argparse.ArgumentParser(
        prog="facevalue",
        description="Teach a machine with your face. An agent works at a grip-selection task; "
        "you press a key when it does something you do not want, and it learns, from your "
        "facial landmarks, to predict those presses and correct itself before you press.",
    )
    parser.add_argument("--version", action="version", version=f"facevalue {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    given = next((a for a in argv if not a.startswith("-")), None) if argv is not None else None
    modules = {c.module for c in COMMANDS.values()} if argv is None else \
        {COMMANDS[given].module} if given in COMMANDS else set()
    added = set()
    for name, command in COMMANDS.items():
        if command.module in modules:
            if command.module not in added:  # a module adds its commands together, in this order
                importlib.import_module(f"{__package__}.commands.{command.module}").add(sub)
                added.add(command.module)
        else:
            sub.add_parser(name, help=command.help)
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
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parse(build_parser(argv), argv)
        check_counts(args)
        with stopping_signals():
            code = args.handler(args) or 0
        sys.stdout.flush()  # here, not at exit: a reader that left is seen below
        return code
    except BrokenPipeError:  # stdout's reader left (| head): quiet, as other tools are
        return _reader_left()
    except CommandError as error:
        print(f"facevalue: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a path the system refused (too long, unreadable): one line, not a traceback
        print(f"facevalue: {os_error(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("facevalue: interrupted", file=sys.stderr)
        return 130
    except SystemExit as done:  # argparse's --help and its errors, which flush their output here too
        if done.code == 0:
            try:
                sys.stdout.flush()
            except BrokenPipeError:
                return _reader_left()
        raise


def _reader_left() -> int:
    """What a command does when stdout's reader is gone: nothing more is
    written to it (not even at exit, where Python would say "Exception
    ignored"), and it ends as a process killed by SIGPIPE would, 128 + 13."""
    import signal

    stdout_gone()
    return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
