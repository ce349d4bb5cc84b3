"""``facevalue run``: a live session in the terminal."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..console import CommandError, listed, variant_help


def add(sub: argparse._SubParsersAction) -> None:
    from ...engine.names import AGENTS, BLIND
    from ...engine.sensor.sensors import SENSORS
    from ...engine.world.populations import POPULATIONS

    APP_SENSORS = {name: sensor for name, sensor in SENSORS.items() if sensor.in_app}
    run = sub.add_parser(
        "run",
        help="a live session in the terminal (simulated user without a camera)",
        description="A live face-valuing session: the agent works at the grip-selection task "
        "while the camera watches your face; press space when it does something you do not "
        "want. Without a camera (or with --user simulated) a simulated user drives the face "
        "and the feedback, and you can press on top. Every session is recorded in --sessions-dir "
        "(./sessions) unless --no-record; keys: space feedback, p pause, n step, s save, ? help, q quit.",
    )
    run.add_argument("--user", default="webcam", help="webcam (you; a simulated user when there is no camera) or simulated")
    run.add_argument("--agent", default=None,
                     help=f"{listed(AGENTS, last=', ')}, or {BLIND} (one of them at random, not from --seed; "
                     "named only when the session ends, however it ends, and in the record's last line); "
                     "default: the kind that saved --load-agent or --load-critic, else face-sarsa")
    run.add_argument("--grips", type=int, default=4, help="grips at the station (default 4)")
    objects = run.add_mutually_exclusive_group()
    objects.add_argument("--objects", type=int, default=4, help="objects the agent meets (default 4)")
    objects.add_argument("--infinite", action="store_true", help="a new object every episode")
    run.add_argument("--episodes", type=int, default=15, help="episodes in the session (default 15)")
    run.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    run.add_argument("--load-agent", metavar="PATH", help="start from an agent saved with 's'")
    run.add_argument("--load-critic", metavar="PATH", help="start a fresh agent (without --agent, of the kind that "
                     "saved this critic with 's'): face-sarsa learns from the presses shaped by it, also with other "
                     "grips or objects; an actor-critic's actor learns from it, with the same grips and objects")
    run.add_argument("--camera", default="0", metavar="INDEX|PATH", help="camera index, video file or image folder (default 0)")
    run.add_argument("--step-seconds", type=float, default=0.3, metavar="S", help="seconds between agent steps (default 0.3)")
    run.add_argument("--no-record", action="store_true", help="do not write a session record")
    run.add_argument("--sessions-dir", default="sessions", metavar="DIR", help="where records go (default ./sessions)")
    run.add_argument("--population", default="default", help=f"simulated users: {listed(POPULATIONS)}")
    run.add_argument("--variant", default="tuned", help=variant_help("tuned"))
    run.add_argument("--sensor", default="landmarks",
                     help=f"with --user simulated: how its face is seen, {listed(APP_SENSORS)}; the face panel "
                     "shows what MediaPipe found")
    run.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from ...engine.run.live_config import RunConfig, agent_for, build_agent, parse_camera

    try:
        config = RunConfig(
            user=args.user, agent=agent_for(args.agent, args.load_agent, args.load_critic), grips=args.grips,
            objects=None if args.infinite else args.objects,
            episodes=args.episodes, seed=args.seed, load_agent=args.load_agent, load_critic=args.load_critic,
            camera=parse_camera(args.camera), step_seconds=args.step_seconds, record=not args.no_record,
            sessions_dir=args.sessions_dir, population=args.population, variant=args.variant,
            sensor=args.sensor,
        )
        parts = build_agent(config)
    except ValueError as error:
        raise CommandError(str(error)) from None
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
    for line in app.live.outcome().lines():
        print(line)
    return app.return_code or 0
