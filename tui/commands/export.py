"""``facevalue export``: session records as datasets, their steps, episodes
and sessions as typed tables (``engine.run.datasets``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import COMMANDS
from ..console import CommandError, os_error, writable_folder

FORMATS = ("parquet", "minari", "csv")
#: What each format needs beyond the base install: its module and the extra that brings it.
CHOICES = f"{', '.join(FORMATS[:-1])} or {FORMATS[-1]}"
NEEDS = {"parquet": ("pyarrow", "datasets"), "minari": ("minari", "minari")}


def add(sub: argparse._SubParsersAction) -> None:
    export = sub.add_parser(
        "export",
        help=COMMANDS["export"].help,
        description="Writes session records (.jsonl files, or every .jsonl in a folder) as three tables with one "
        "schema each, every column typed: OUT/steps (a row per step: what the agent saw, its action, the press, "
        "the 68 face landmarks), OUT/episodes (a row per episode) and OUT/sessions (a row per record: its "
        "header's fields). They join on their 'record' column. Parquet (pyarrow: pip install "
        "'facevalue[datasets]') keeps the landmarks as 68 points of x, y and reads back typed in pyarrow, "
        "pandas and polars; CSV has a column per coordinate, true/false flags and a datapackage.json "
        "(Frictionless) describing them. Minari (pip install 'facevalue[minari]') writes the recorded episodes as "
        "transitions of facevalue/FaceValuing-v0 (mask_in_obs=True), in its spaces, at OUT/DATASET_ID: "
        "minari.load_dataset(DATASET_ID) with MINARI_DATASETS_PATH=OUT reads it; the records must share one task. "
        "Torn or malformed lines are skipped, each named in a warning. "
        "The files are owner-only (0600): landmarks are biometric data.",
    )
    export.add_argument("paths", metavar="RECORD_OR_DIR", nargs="+",
                        help="session records, or folders of them (each .jsonl in it)")
    export.add_argument("--format", default="parquet", metavar="FORMAT",
                        help=f"{CHOICES} (default parquet)")
    export.add_argument("--out", required=True, metavar="DIR", help="the folder to write the tables in "
                        "(made 0700 if need be)")
    export.add_argument("--dataset-id", default="facevalue/records-v0", metavar="ID",
                        help="with --format minari: the dataset's id, NAMESPACE/NAME-vN (default facevalue/records-v0)")
    export.add_argument("--force", action="store_true", help="replace an earlier export's files in --out")
    export.add_argument("--quiet", action="store_true", help="no progress bar")
    export.set_defaults(handler=_export)


def _export(args: argparse.Namespace) -> int:
    from rich.console import Console

    from ...engine.run.record import find_sessions

    if args.format not in FORMATS:
        raise CommandError(f"--format {args.format}: unknown format; expected {CHOICES}")
    if args.format == "minari":
        from ...engine.run.minari_dataset import check_dataset_id

        try:
            check_dataset_id(args.dataset_id)
        except ValueError as error:
            raise CommandError(f"--dataset-id {error}") from None
    found = {}  # a path named twice (or a file and its folder) is read once
    for given in args.paths:
        if Path(given, "study.json").is_file() and Path(given, "log.jsonl").is_file():
            raise CommandError(f"{given}: is a study folder (its log.jsonl is not a session record); expected its "
                               f"participants' records, e.g. {given}/participants/P01")
        try:
            for path in find_sessions(given):
                found.setdefault(path.resolve(), path)
        except ValueError as error:
            raise CommandError(str(error)) from None
        except OSError as error:
            raise CommandError(os_error(error)) from None
    paths = list(found.values())
    # what the user typed is checked before what the machine has
    if args.format in NEEDS:
        import importlib

        module, extra = NEEDS[args.format]
        try:
            importlib.import_module(module)
        except ImportError:
            raise CommandError(f"--format {args.format} needs {module}, which is not installed: pip install "
                               f"'facevalue[{extra}]' (or --format csv)") from None
    made = not Path(args.out).exists()
    out = writable_folder(args.out, "--out", mode=0o700)
    try:
        if args.format == "minari":
            return _minari(args, paths, out)
        written, counts, problems = _write(args, paths, out)
    except CommandError:
        if made and not any(out.iterdir()):  # refused: no empty folder left behind either
            out.rmdir()
        raise
    err = Console(stderr=True, highlight=False)
    for problem in problems:
        err.print(f"warning: {problem}", markup=False, soft_wrap=True)
    print(f"exported {len(paths)} record{'s' if len(paths) != 1 else ''} ({counts['steps']} steps, "
          f"{counts['episodes']} episodes{f', {len(problems)} lines skipped' if problems else ''}) to {args.out}: "
          f"{', '.join(p.name for p in written)}")
    return 0


def _read(paths: list[Path], err, quiet: bool):
    """Each record of ``paths``, read by the one reader; one that is not a record stops the export."""
    import warnings

    from ...engine.run.record import read_session
    from ..pilot_view import progress_bar

    with progress_bar(err, "export", enabled=not quiet and len(paths) > 1 and err.is_terminal) as progress:
        for done, path in enumerate(paths):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the reader's problems are printed at the end, once each
                try:
                    record = read_session(path)
                except ValueError as error:  # not a record: nothing is written
                    raise CommandError(f"{error}; nothing exported (leave it out, or move it)") from None
                except OSError as error:  # a file it may not read: its name and why
                    raise CommandError(f"{os_error(error)}; nothing exported") from None
            yield record
            progress(done + 1, len(paths))


def _minari(args: argparse.Namespace, paths: list[Path], out: Path) -> int:
    from rich.console import Console

    from ...engine.run import minari_dataset
    from ..pilot_view import progress_bar

    err = Console(stderr=True, highlight=False)
    records = list(_read(paths, err, args.quiet))
    try:
        with progress_bar(err, "minari", enabled=not args.quiet and len(paths) > 1 and err.is_terminal) as progress:
            folder, kept, said = minari_dataset.write(records, out, args.dataset_id, force=args.force,
                                                      progress=progress)
    except (ValueError, FileExistsError) as error:
        raise CommandError(f"--format minari: {error}") from None
    except OSError as error:
        raise CommandError(f"--out {args.out}: cannot write the dataset ({os_error(error)})") from None
    for problem in [p for r in records for p in r.problems] + said:
        err.print(f"warning: {problem}", markup=False, soft_wrap=True)
    steps = sum(len(r.steps) for r in records)
    print(f"exported {len(paths)} record{'s' if len(paths) != 1 else ''} ({kept} whole episodes of {steps} steps) "
          f"to {folder}: minari.load_dataset({args.dataset_id!r}) with MINARI_DATASETS_PATH={args.out}")
    return 0


def _write(args: argparse.Namespace, paths: list[Path], out: Path):
    """Every record of ``paths`` into ``out``: the files written, the rows of each table and the lines skipped."""
    from rich.console import Console

    from ...engine.experiments.outputs import FolderInUse, hold_folder
    from ...engine.run.datasets import Export, output_names

    earlier = [name for name in output_names(args.format) if (out / name).exists()]
    if earlier and not args.force:
        raise CommandError(f"--out {args.out}: holds an earlier export ({', '.join(earlier)}); expected a new "
                           "folder, or --force to replace it")
    err = Console(stderr=True, highlight=False)
    problems = []
    try:
        with hold_folder(out, "facevalue export"), Export(out, args.format) as exporting:
            for record in _read(paths, err, args.quiet):
                exporting.add(record)
                problems += record.problems
            written = exporting.close()
    except FolderInUse as error:
        raise CommandError(f"--out {args.out}: {error}") from None
    except OSError as error:
        raise CommandError(f"--out {args.out}: cannot write the export ({os_error(error)})") from None
    return written, exporting.counts, problems
