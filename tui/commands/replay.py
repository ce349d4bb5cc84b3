"""``facevalue replay``: a recorded session shown again in the app's screen
(tui/replay_app.py)."""

from __future__ import annotations

import argparse
import sys

from . import COMMANDS
from ..console import REPLAY_SPEEDS, CommandError

SLOWEST, FASTEST = REPLAY_SPEEDS[0], REPLAY_SPEEDS[-1]


def add(sub: argparse._SubParsersAction) -> None:
    replay = sub.add_parser(
        "replay",
        help=COMMANDS["replay"].help,
        description="Replays a session record (.jsonl) in the app's screen: the task, the plots and the face "
        "panel (the recorded landmarks), at the session's pace (its step time; a pilot's at 0.3 s) or --speed "
        "times it, with no camera and no agent: how to review a participant's session on any machine. "
        "Keys: p or space pause, "
        "n step, left/right the previous/next episode, +/- faster/slower, ? help, q quit. A blind record "
        "replays blind: the agent is named as the session's screen named it (hidden, or a study's condition "
        "code). Torn or malformed lines are skipped, each named in one warning; the record is only read.",
    )
    replay.add_argument("record", metavar="RECORD",
                        help="a session record from facevalue run, study run or pilot --record")
    replay.add_argument("--speed", type=float, default=1.0, metavar="X",
                        help=f"times the recorded pace, {SLOWEST:g} to {FASTEST:g}, as far as +/- go (default 1; "
                        "10: ten times faster)")
    replay.add_argument("--episode", type=int, metavar="N", help="start at episode N (from 1)")
    replay.add_argument("--paused", action="store_true", help="start paused")
    replay.set_defaults(handler=_replay)


def _replay(args: argparse.Namespace) -> int:
    import math
    import warnings

    from ...engine.run.record import read_session
    from ..replay_run import Replay

    if not (math.isfinite(args.speed) and SLOWEST <= args.speed <= FASTEST):
        raise CommandError(f"--speed {args.speed:g}: expected {SLOWEST:g} to {FASTEST:g} (1: the recorded pace)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the reader's problems are said below, once each
            replay = Replay(read_session(args.record))
    except ValueError as error:
        raise CommandError(str(error)) from None
    start = 1  # the first step
    if args.episode is not None:
        start = replay.episode_start(args.episode)
        if start is None:
            numbers = [run.episode + 1 for run in replay.runs]
            raise CommandError(f"--episode {args.episode}: not in {args.record}; expected one of its episodes, "
                               f"{numbers[0]} to {numbers[-1]}")
    if not sys.stdout.isatty():
        raise CommandError("'facevalue replay' needs a terminal: stdout is not one (try it in a terminal or over "
                           "ssh -t; facevalue report summarises a record without one)")
    from ..replay_app import ReplayApp

    app = ReplayApp(replay, speed=args.speed, playing=not args.paused, start=start)
    app.run()
    for problem in replay.record.problems:  # shown in the app too; here they stay on the terminal
        print(f"warning: {problem}", file=sys.stderr)
    return app.return_code or 0

