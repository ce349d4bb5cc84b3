"""``facevalue run``: a live session in the terminal."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from . import COMMANDS
from ..console import (CommandError, add_fields, count_help, field_help, listed, said_after_app, said_stopped,
                       variant_help)

#: ``RunConfig``'s fields that are options of their own (``--step-seconds`` for ``step_seconds``).
OPTIONS = ("user", "grips", "episodes", "seed", "load_agent", "load_critic", "step_seconds", "sessions_dir",
           "population", "variant", "sensor")


def add(sub: argparse._SubParsersAction) -> None:
    from ...engine.names import AGENTS, BLIND
    from ...engine.run.live_config import RunConfig
    from ...engine.sensor.modalities import MODALITIES
    from ...engine.sensor.sensors import SENSORS
    from ...engine.world.populations import POPULATIONS

    APP_SENSORS = {name: sensor for name, sensor in SENSORS.items() if sensor.in_app}
    run = sub.add_parser(
        "run",
        help=COMMANDS["run"].help,
        description="A live face-valuing session: the agent works at the grip-selection task "
        "while the camera watches your face; press space when it does something you do not "
        "want. Without a camera (or with --user simulated) a simulated user drives the face "
        "and the feedback, and you can press on top. Every session is recorded in --sessions-dir "
        "(./sessions) unless --no-record; keys: space feedback, p pause, n step, s save, ? help, q quit.",
    )
    add_fields(run, RunConfig, OPTIONS, load_agent=dict(metavar="PATH"), load_critic=dict(metavar="PATH"),
               step_seconds=dict(metavar="S"), sessions_dir=dict(metavar="DIR"),
               population=dict(help=f"simulated users: {listed(POPULATIONS)}"),
               variant=dict(help=variant_help(RunConfig.variant)),
               **{name: dict(type=int, metavar="N", help=count_help(name, field_help(RunConfig)[name],
                                                                    getattr(RunConfig, name)))
                  for name in ("episodes", "grips")},
               sensor=dict(help=f"with --user simulated: how its face is seen, {listed(APP_SENSORS)}; the face "
                           "panel shows what MediaPipe found"))
    run.add_argument("--agent", default=None,
                     help=f"{listed(AGENTS, last=', ')}, or {BLIND} (one of them at random, not from --seed; "
                     "named only when the session ends, however it ends, and in the record's last line); "
                     "default: the kind that saved --load-agent or --load-critic, else face-sarsa")
    objects = run.add_mutually_exclusive_group()
    objects.add_argument("--objects", type=int, default=RunConfig.objects,
                         help=f"objects the agent meets (default {RunConfig.objects})")
    objects.add_argument("--infinite", action="store_true", help="a new object every episode")
    run.add_argument("--modalities", metavar="LIST", default=None,
                     help="what of your body language the agent reads beside your face, comma-separated: "
                     + "; ".join(f"{m.name}: {m.help}" for m in MODALITIES.values())
                     + ". Default: what the agent's variant was selected with, the face alone. The face panel "
                     "shows a line for each beyond the face. Your camera needs each one's model bundle installed "
                     "(facevalue models install); a simulated user's are read with --sensor landmarks only; "
                     "a task agent is given them and ignores them")
    run.add_argument("--camera", default="0", metavar="INDEX|PATH", help="camera index, video file or image folder (default 0)")
    run.add_argument("--no-record", action="store_true", help="do not write a session record")
    run.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from ...engine.run.live_config import RunConfig, agent_for, build_agent, missing_bundles, parse_camera

    try:
        config = RunConfig(**{name: getattr(args, name) for name in OPTIONS},
                           agent=agent_for(args.agent, args.load_agent, args.load_critic),
                           objects=None if args.infinite else args.objects, camera=parse_camera(args.camera),
                           record=not args.no_record, modalities=args.modalities)
        parts = build_agent(config)
    except ValueError as error:
        raise CommandError(str(error)) from None
    if (missing := missing_bundles(config)) is not None:
        raise CommandError(missing)
    if config.record:
        sessions = Path(config.sessions_dir)
        try:
            sessions.mkdir(mode=0o700, parents=True, exist_ok=True)
        except OSError as error:
            raise CommandError(f"--sessions-dir {config.sessions_dir}: cannot create it ({error.strerror})") from None
        if not os.access(sessions, os.W_OK | os.X_OK):
            raise CommandError(f"--sessions-dir {config.sessions_dir}: not writable; expected a folder you can write to")
    if not sys.stdout.isatty():
        raise CommandError("'facevalue run' needs a terminal: stdout is not one (try it in a terminal or over ssh -t)")
    from ..app import FaceValueApp

    app = FaceValueApp(config, parts=parts)
    app.run()
    said = said_after_app(app.live.outcome().lines())
    if (app.return_code or 0) > 128:  # a signal ended it: the record is closed, the terminal restored
        return said_stopped(app.return_code - 128)
    if not said:  # the terminal hung up with no SIGHUP (the app saw it go): as if one had come
        return 128 + signal.SIGHUP
    return app.return_code or 0
