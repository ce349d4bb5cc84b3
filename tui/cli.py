"""The ``facevalue`` command line.

Each subcommand imports what it needs only when it runs, so ``--help`` is
instant and a headless command never loads Textual.
"""

from __future__ import annotations

import argparse
import sys

from engine import __version__


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def _not_built(name: str, issue: int):
    def handler(args: argparse.Namespace) -> int:
        raise CommandError(f"'facevalue {name}' is not built yet (issue {issue}).")

    return handler


# --- bench ---------------------------------------------------------------


def _bench_learner(args: argparse.Namespace) -> int:
    import json

    from engine.bench import bench_learner

    print(json.dumps(bench_learner(steps=args.steps, grips=args.grips, seed=args.seed), indent=2))
    return 0


def _add_bench(sub: argparse._SubParsersAction) -> None:
    bench = sub.add_parser("bench", help="measure speed (JSON on stdout)", description="Benchmarks; each prints JSON.")
    which = bench.add_subparsers(dest="bench", metavar="WHAT", required=True)
    learner = which.add_parser(
        "learner",
        help="steps/s of each learner, features included",
        description="Steps per second of face-sarsa, face-ac, task-sarsa and task-ac, "
        "including feature construction from a 68-point face.",
    )
    learner.add_argument("--steps", type=int, default=20000, help="steps timed per agent (default 20000)")
    learner.add_argument("--grips", type=int, default=8, help="grips in the task (default 8: 10 actions)")
    learner.add_argument("--seed", type=int, default=0)
    learner.set_defaults(handler=_bench_learner)
    tracker = which.add_parser("tracker", help="ms per frame of the face tracker")
    tracker.set_defaults(handler=_not_built("bench tracker", 4))
    tui = which.add_parser("tui", help="ms per step of the app and bytes/s to the terminal")
    tui.set_defaults(handler=_not_built("bench tui", 5))


# --- the parser ------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="facevalue",
        description="Teach a machine with your face. An agent works at a grip-selection task; "
        "you press a key when it does something you do not want, and it learns, from your "
        "facial landmarks, to predict those presses and correct itself before you press.",
    )
    parser.add_argument("--version", action="version", version=f"facevalue {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = sub.add_parser("run", help="a live session in the terminal (simulated user without a camera)")
    run.set_defaults(handler=_not_built("run", 5))
    pilot = sub.add_parser("pilot", help="scripted experiments with simulated users")
    pilot.set_defaults(handler=_not_built("pilot", 3))
    report = sub.add_parser("report", help="summarise recorded sessions")
    report.set_defaults(handler=_not_built("report", 3))
    landmarks = sub.add_parser("landmarks", help="68 face landmarks from an image or video")
    landmarks.set_defaults(handler=_not_built("landmarks", 4))
    models = sub.add_parser("models", help="install or inspect the face-landmark model")
    models.set_defaults(handler=_not_built("models", 4))
    _add_bench(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args) or 0
    except CommandError as error:
        print(f"facevalue: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("facevalue: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
