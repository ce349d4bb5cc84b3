"""What every command of the ``facevalue`` command line shares: its one-line
error, the console it prints to, and the options (and their checks) that
several commands take. Cheap to import: ``--help`` reads it."""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys
from collections.abc import Callable, Mapping
from pathlib import Path


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def console():
    """stdout; 120 columns when it is not a terminal (rich would use 80). A
    reader that leaves (``| head``) ends the command as ``cli.main`` has it
    (rich's own would exit with status 1)."""
    from rich.console import Console

    class Stdout(Console):
        def on_broken_pipe(self) -> None:
            raise BrokenPipeError

    out = Stdout(highlight=False)
    if not out.is_terminal and "COLUMNS" not in os.environ:
        out = Stdout(highlight=False, width=120)
    return out


def os_error(error: OSError) -> str:
    """``error`` as one line, its file named (a long name shortened)."""
    name = "" if error.filename is None else str(error.filename)
    if len(name) > 80:
        name = f"{name[:40]}…{name[-20:]} ({len(name)} characters)"
    what = error.strerror or str(error)
    return f"{name}: {what}" if name else what


def write_results(write: Callable, results, out) -> list:
    """``write(results, out)``: the files a run writes into ``--out``, or the
    command line's one-line error if it cannot."""
    try:
        return write(results, out)
    except OSError as error:
        raise CommandError(f"--out {out}: cannot write the results ({error.strerror or error})") from None


# --- options several commands take ---------------------------------------------


def field_help(spec: type) -> dict[str, str]:
    """Each field of the dataclass ``spec`` that has a ``#:`` comment above
    it, the comment as one line of help: ``Episodes per session.`` becomes
    ``episodes per session``. Read from the class's lines in its module's
    file (``inspect.getsource`` would tokenize it: too slow for ``--help``)."""
    try:
        lines = Path(sys.modules[spec.__module__].__file__).read_text(encoding="utf-8").splitlines()
        start = next(i for i, line in enumerate(lines) if line.lstrip().startswith((f"class {spec.__name__}:",
                                                                                    f"class {spec.__name__}(")))
    except (OSError, TypeError, StopIteration):  # no source: options without help
        return {}
    indent = len(lines[start]) - len(lines[start].lstrip())
    found, comment = {}, []
    for line in lines[start + 1:]:
        if line.strip() and len(line) - len(line.lstrip()) <= indent:  # the class has ended
            break
        line = line.strip()
        if line.startswith("#:"):
            comment.append(line[2:].strip())
            continue
        name = line.partition(":")[0]
        if comment and name.isidentifier():
            text = " ".join(comment).replace("``", "").rstrip(".").replace("%", "%%")  # argparse formats help with %
            found[name] = text[:1].lower() + text[1:]
        comment = []
    return found


def add_fields(parser: argparse.ArgumentParser, spec: type, names: tuple[str, ...], **own: dict) -> None:
    """An option for each of ``names``, fields of the dataclass ``spec``:
    ``--max-steps`` for ``max_steps``, its default the field's, its type the
    default's (a number) and its help the field's ``#:`` comment and the
    default; ``own[name]``: that option's own argparse keywords (a help
    listing a registry, which says its default itself; a type that reads a list)."""
    helps = field_help(spec)
    defaults = {f.name: f.default for f in dataclasses.fields(spec)}
    for name in names:
        default = defaults[name]
        options = {"default": default, "help": helps.get(name, "") + ("" if default is None else f" (default {default})")}
        if type(default) in (int, float):
            options["type"] = type(default)
        parser.add_argument(f"--{name.replace('_', '-')}", **{**options, **own.get(name, {})})


def listed(registry: Mapping[str, object], about: Callable[[object], str] = lambda spec: spec.help,
           last: str = " or ") -> str:
    """Each name of a registry (``engine.names.AGENTS``, ``POPULATIONS``,
    ``SENSORS``...) with its one line, for an option's help: ``a (what a
    is), b (...) or c (...)``. A new entry needs no edit here."""
    items = [f"{name} ({about(spec)})" for name, spec in registry.items()]
    text = items[0] if len(items) == 1 else f"{', '.join(items[:-1])}{last}{items[-1]}"
    return text.replace("%", "%%")  # argparse formats help with %


def variant_help(default: str) -> str:
    """``--variant``'s help (run and pilot): each variant file's summary
    (``engine.learning.variants.VARIANTS``)."""
    from ..engine.learning.variants import VARIANTS

    return f"agent settings (default {default}): {listed(VARIANTS, about=lambda spec: spec.summary)}"


def int_list(text: str) -> tuple[int, ...]:
    """``2,4,8`` (argparse names the option in its message)."""
    try:
        values = tuple(int(v) for v in text.split(","))  # an empty item is refused, not skipped
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected whole numbers separated by commas, e.g. 2,4,8") from None
    if min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected whole numbers of at least 1, e.g. 2,4,8")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"{text!r}: names a setting twice; expected each number once, e.g. 2,4,8")
    return values


#: The range of each count option, checked as the command line is read and
#: said in its --help: enough for any run the project makes, and small enough
#: that a typo (--users 99999999999999999999) is refused, not run out of memory.
#: Grips: one digit each on the app's screen. A command may narrow a range
#: (``parser.set_defaults(count_ranges=...)``: bench sensor needs 50 frames).
COUNT_RANGES = {"users": (1, 10_000), "episodes": (1, 10_000), "workers": (1, 512), "trials": (1, 10_000),
                "grips": (1, 9), "frames": (1, 100_000), "detect_frames": (1, 100_000), "repeats": (1, 1_000)}


def count_help(name: str, what: str, default, ranges: Mapping[str, tuple[int, int]] | None = None) -> str:
    """A count option's help: what it is, its range and its default."""
    low, high = {**COUNT_RANGES, **(ranges or {})}[name]
    return f"{what}, {low} to {high} (default {default})"


#: The replay's speeds, times the recorded pace: what its +/- keys step
#: through, and what --speed may be (any number from the first to the last).
REPLAY_SPEEDS = (0.1, 0.25, 0.5, 1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1000)


def check_counts(args: argparse.Namespace) -> None:
    """Refuses, in one line, every count option outside its range
    (``COUNT_RANGES``, or the command's own ``count_ranges``), each of a
    list's numbers too: run as the command line is read, before any command
    starts. All of them at once, not one a run."""
    wrong = []
    for name, (low, high) in {**COUNT_RANGES, **getattr(args, "count_ranges", {})}.items():
        value = getattr(args, name, None)
        several = isinstance(value, tuple)
        if any(type(v) is int and not low <= v <= high for v in (value if several else (value,))):
            shown = ",".join(map(str, value)) if several else value
            wrong.append(f"--{name.replace('_', '-')} {shown}: expected {'whole numbers' if several else 'a whole number'} "
                         f"from {low} to {high}")
    if wrong:
        raise CommandError("; ".join(wrong))


def grip_list(text: str) -> tuple[int, ...]:
    """``--grips 2,4,8``: each in ``COUNT_RANGES``' range, the grips ``facevalue run`` can show (one digit each)."""
    values = int_list(text)
    low, high = COUNT_RANGES["grips"]
    if max(values) > high:
        raise argparse.ArgumentTypeError(f"{text!r}: expected {low} to {high} grips each, as facevalue run has "
                                         "(one digit per grip on screen)")
    return values


def writable_folder(folder: str, option: str, mode: int = 0o777) -> Path:
    """``folder``, made if need be; refused unless it is a folder this process may write in."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise CommandError(f"{option} {folder}: is a file; expected a folder")
    try:
        path.mkdir(mode=mode, parents=True, exist_ok=True)
    except OSError as error:
        raise CommandError(f"{option} {folder}: cannot make this folder ({error.strerror or error})") from None
    if not os.access(path, os.W_OK):
        raise CommandError(f"{option} {folder}: this folder is not writable")
    return path


# --- where the sessions run (pilot and sweep) ----------------------------------


def add_modalities_option(parser: argparse.ArgumentParser) -> None:
    """``--modalities``: what of the body the face agents read (issue 25)."""
    from ..engine.sensor.modalities import MODALITIES

    parser.add_argument("--modalities", metavar="LIST", default=None,
                        help="what of the person's body language the face agents read, comma-separated: "
                        + "; ".join(f"{m.name}: {m.help}" for m in MODALITIES.values())
                        + " (default: what the agent's variant was selected with, the face alone)")


def modality_changes(args: argparse.Namespace) -> tuple[str, ...]:
    """``--modalities`` as a ``--set`` change (none without it), checked."""
    from ..engine.sensor.modalities import parse_modalities

    if args.modalities is None:
        return ()
    try:
        names = parse_modalities(args.modalities)
        if "face" not in names:
            raise ValueError("the face is always read: expected face and others, like face,head")
        return (f"modalities={','.join(names)}",)
    except ValueError as error:
        raise CommandError(f"--modalities {args.modalities}: {error}") from None


def add_executor_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--executor", default="pool", choices=("pool", "dask"),
                        help="where the sessions run: pool (default: processes on this machine) or dask (a "
                        "local Dask cluster of --workers processes, or the cluster at --scheduler)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:8786",
                        help="with --executor dask: a running Dask scheduler, whose workers run the sessions "
                        "(default: $DASK_SCHEDULER_ADDRESS, else a local cluster)")


def open_executor(args: argparse.Namespace, stack):
    """The executor ``--workers``, ``--executor`` and ``--scheduler`` name,
    started (a Dask cluster connected) inside ``stack``. A signal that ends
    the command (``stopping_signals``) ends the run through it, which stops
    its workers."""
    from ..engine.errors import ConfigError
    from ..engine.experiments.executors import make_executor

    scheduler = args.scheduler
    if args.executor == "dask" and not scheduler:
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None  # the variable Dask's own tools read
    try:
        executor = make_executor(args.workers, args.executor, scheduler)
        if hasattr(executor, "__enter__"):
            stack.enter_context(executor)
    except ConfigError as error:
        raise CommandError(error.naming(f"--{error.field.replace('_', '-')}")) from None
    return executor


# --- signals ---------------------------------------------------------------------

#: The signals that end a command as an exception would: SIGTERM (kill, a batch
#: scheduler) and SIGHUP (its terminal closed). Killed outright, a pilot left its
#: pool's workers and fork server running, a sweep's trial stayed "running" and a
#: headless study session's record had no end line. SIGINT is Python's own
#: KeyboardInterrupt ("facevalue: interrupted"); the app takes SIGTERM and
#: SIGINT on its event loop (panels.end_on_signals).
STOPPING_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class stopping_signals:
    """While inside: each of ``STOPPING_SIGNALS`` says "facevalue: stopped
    (SIGTERM)" and raises ``SystemExit(128 + signal)``, so that every
    ``finally`` runs (the pool stops its workers, a record gets its end line,
    a lock is let go). The handlers before are put back after; only in the
    main thread, where Python runs signal handlers."""

    def __enter__(self) -> stopping_signals:
        import threading

        self.previous = {}
        if threading.current_thread() is threading.main_thread():
            self.previous = {number: signal.signal(number, _stop) for number in STOPPING_SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for number, handler in self.previous.items():
            signal.signal(number, handler)


def _stop(signum, frame) -> None:
    for number in STOPPING_SIGNALS:  # a second one, while the workers stop, kills at once
        signal.signal(number, signal.SIG_DFL)
    raise SystemExit(said_stopped(signum))


def said_stopped(signum: int) -> int:
    """Says "facevalue: stopped (SIGTERM)" for ``signum`` and gives the
    status of a command it ended, 128 + it: here for the command line's
    handlers, and for an app that a signal ended on its event loop."""
    try:
        print(f"facevalue: stopped ({signal.Signals(signum).name})", file=sys.stderr, flush=True)
    except (OSError, ValueError):  # a terminal that hung up: nowhere to say it
        pass
    return 128 + signum


def said_after_app(lines) -> bool:
    """Prints ``lines`` (what an app's session came to) on stdout, the
    terminal the app ran in. False if the terminal hung up (a dropped SSH
    link: the writes fail), its stdout then sent to /dev/null so that nothing
    is tried again at exit (where Python would fail with status 120)."""
    try:
        for line in lines:
            print(line)
        sys.stdout.flush()
    except OSError:
        stdout_gone()
        return False
    return True


def stdout_gone() -> None:
    """Nothing more is written to stdout, not even what is buffered for it (its reader or terminal is gone)."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # no file descriptor (a test's stdout)
        pass
