"""``facevalue report``: a summary of recorded sessions, or a pilot's
results shown again."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import COMMANDS
from ..console import CommandError, console, os_error


def add(sub: argparse._SubParsersAction) -> None:
    report = sub.add_parser(
        "report",
        help=COMMANDS["report"].help,
        description="A summary table and a plot of cumulative steps per episode for one session "
        "record (.jsonl) or every record in a folder. Torn or malformed lines are skipped with a "
        "warning that names them. A pilot's --out folder (its results.json) shows the pilot's "
        "table and plots again.",
    )
    report.add_argument("paths", metavar="PATH", nargs="+", help="session files, folders of them, or a pilot's --out folder")
    report.add_argument("--json", action="store_true", help="the summary as JSON on stdout")
    report.add_argument("--no-plot", action="store_true", help="no plot")
    report.set_defaults(handler=_report)



def _report(args: argparse.Namespace) -> int:
    import json
    import warnings

    from rich.console import Console

    from ...engine.experiments.results import read_results
    from ...engine.run.record import find_sessions, read_session
    from ..pilot_view import episode_table, report_plot, report_table, session_summary

    err = Console(stderr=True, highlight=False)
    pilots, found = [], {}  # a path named twice (or a file and its folder) is read once
    try:
        for given in args.paths:
            try:
                pilot = Path(given, "results.json").is_file() and not any(Path(given).glob("*.jsonl"))
            except PermissionError as error:  # a folder this process may not look in: named, not its results.json
                raise CommandError(f"{given}: {error.strerror}") from None
            if pilot:
                pilots.append(read_results(given))  # a pilot's --out folder, checked whole
                continue
            if Path(given, "study.json").is_file() and Path(given, "log.jsonl").is_file():
                raise CommandError(f"{given}: is a study folder (its log.jsonl is not a session record); expected "
                                   f"'facevalue study report {given}', or one of its records in {given}/participants/")
            for path in find_sessions(given):
                found.setdefault(path.resolve(), path)
    except ValueError as error:
        raise CommandError(str(error)) from None
    if pilots and not (args.json and found):  # with sessions too, the JSON holds both
        _report_pilots(pilots, json_out=args.json, plot=not args.no_plot)
        if not found:
            return 0
    paths = list(found.values())
    records, failed = [], []
    for path in paths:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the reader's problems are printed below, once each
            try:
                record = read_session(path)
            except ValueError as error:
                failed.append(str(error))
                continue
            except OSError as error:  # a file it may not read: its name and why, not "[Errno 13] ..."
                failed.append(os_error(error))
                continue
        records.append(record)
        for problem in record.problems:
            err.print(f"warning: {problem}", markup=False, soft_wrap=True)
    if not records:
        raise CommandError(failed[0] if len(failed) == 1 else
                           f"{' '.join(args.paths)}: none of the {len(failed)} .jsonl files is a session record "
                           f"({failed[0]})")
    for message in failed:
        err.print(f"warning: skipped {message}", markup=False, soft_wrap=True)
    summaries = [session_summary(r) for r in records]
    if args.json:
        print(json.dumps({"sessions": summaries, "skipped": failed,
                          **({"pilots": [p.to_json() for p in pilots]} if pilots else {})}))
        return 0
    out = console()
    if len(records) == 1:
        out.print(episode_table(records[0]))
    out.print(report_table(summaries, width=out.width))
    if not args.no_plot and any(s["steps"] for s in summaries):
        print(report_plot(summaries, width=out.width, color=out.is_terminal))
    return 0



def _report_pilots(pilots: list, json_out: bool, plot: bool) -> None:
    """``pilots``: ``PilotResults`` that ``read_results`` checked whole (a file cut short or edited by hand
    was refused there, naming its field)."""
    import json

    from .pilot import print_pilot

    if json_out:
        print(json.dumps(pilots[0].to_json() if len(pilots) == 1 else [p.to_json() for p in pilots]))
        return
    out = console()
    for results in pilots:
        print_pilot(out, results, plot)

