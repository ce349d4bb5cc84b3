"""The ``facevalue`` command line.

Each subcommand imports what it needs only when it runs, so ``--help`` is
instant and a headless command never loads Textual.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from ..engine import __version__


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


# --- bench ---------------------------------------------------------------


#: ``--variant`` of run and pilot (``engine.learning.variants``).
VARIANT_HELP = ("agent settings: tuned (the default: chosen by the worst of several user populations, with a "
                "wait learned per user), tuned-fixed-wait (the same with a fixed wait), tuned-on-default (chosen "
                "on the default users alone, before) or thesis (as written)")


def _bench_learner(args: argparse.Namespace) -> int:
    import json

    from ..engine.bench.learner import bench_learner

    if args.steps < 100:
        raise CommandError(f"--steps {args.steps}: expected at least 100 (the default, 20000, times well)")
    if args.grips < 1:
        raise CommandError(f"--grips {args.grips}: expected at least 1")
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
    learner.add_argument("--seed", type=int, default=0, help="seed of the faces, presses and agents (default 0)")
    learner.set_defaults(handler=_bench_learner)
    tracker = which.add_parser(
        "tracker",
        help="ms per frame of the face tracker",
        description="Median and p95 ms per 640x480 frame for FaceLandmarker (VIDEO mode) and for "
        "frame -> 68 points -> 9201 face features, memory over the run, and the camera reader "
        "thread's CPU share at 30 fps.",
    )
    tracker.add_argument("--frames", type=int, default=10000, help="frames through the whole path (default 10000)")
    tracker.add_argument("--detect-frames", type=int, default=2000, help="frames timed for detect_for_video alone (default 2000)")
    tracker.add_argument("--image", metavar="PATH", help="photo of a face (default: scikit-image's astronaut)")
    tracker.add_argument("--cpu-seconds", type=float, default=5.0, help="seconds the 30 fps reader is watched (default 5)")
    tracker.add_argument("--model", metavar="PATH", help="a face_landmarker.task bundle (default: the installed one)")
    tracker.set_defaults(handler=_bench_tracker)
    sensor = which.add_parser(
        "sensor",
        help="the simulated webcam: ms per rendered frame, and the share of each cue MediaPipe recovers",
        description="Median and p95 ms per 640x480 frame of the face renderer (--sensor tracker's webcam, "
        "camera nuisances included) and of render + FaceLandmarker; then, per action unit, the share of a "
        "simulated cue's displacement that MediaPipe reports from the rendered image (negative: the wrong "
        "way) and the residual; then the tracker's error about that in sessions with head motion, its lag "
        "and main patterns (the model --sensor tracker-model runs on). A table, or JSON with --json.",
    )
    sensor.add_argument("--frames", type=int, default=500, help="frames rendered and timed per photo (default 500)")
    sensor.add_argument("--users", type=int, default=8, help="default-population users whose cues are measured (default 8)")
    sensor.add_argument("--amplitude", type=float, default=0.06,
                        help="size of each cue: its main point's movement in inter-ocular distances (default 0.06)")
    sensor.add_argument("--repeats", type=int, default=8, help="times each cue is shown to each user's webcam (default 8)")
    sensor.add_argument("--seed", type=int, default=0, help="seed of the users (default 0)")
    sensor.add_argument("--model", metavar="PATH", help="a face_landmarker.task bundle (default: the installed one)")
    sensor.add_argument("--json", action="store_true", help="print JSON (with the tracker's field per unit) instead of the table")
    sensor.add_argument("--write-model", metavar="FILE",
                        help="also write the measured tracker model as a Python module (what --sensor tracker-model "
                             "runs on: engine/sensor/tracker_fields.py)")
    sensor.set_defaults(handler=_bench_sensor)
    tui = which.add_parser(
        "tui",
        help="ms per step of the app and bytes/s to the terminal",
        description="Runs the app headless (no terminal is touched) with a simulated user and a "
        "stand-in camera at 30 fps; prints the median and p95 time of one agent step including "
        "the widget updates and the screen update, and the bytes per second the app writes "
        "to the terminal (what an SSH link carries).",
    )
    tui.add_argument("--steps", type=int, default=200, help="agent steps timed (default 200)")
    tui.add_argument("--step-seconds", type=float, default=0.3, help="seconds between steps (default 0.3, the thesis')")
    tui.add_argument("--size", default="120x40", help="terminal size WIDTHxHEIGHT (default 120x40)")
    tui.add_argument("--agent", default="face-sarsa", help="agent (default face-sarsa)")
    tui.add_argument("--seed", type=int, default=0)
    tui.add_argument("--colors", default="truecolor", choices=("truecolor", "256"),
                     help="colour system of the counted terminal (default truecolor: the most bytes)")
    tui.add_argument("--plots", default="thread", choices=("thread", "loop"),
                     help="build plot rows in a worker thread (default, as the app does) or on the event loop")
    tui.set_defaults(handler=_bench_tui)
    pilot = which.add_parser(
        "pilot",
        help="sessions/s of the pilot with the pool and with Dask, and the overhead per job",
        description="Runs the same small pilot (infinite, --population, --users, --grips) on the process pool "
        "and on a local Dask cluster at each of --workers; prints sessions per second, CPU seconds per session, "
        "the workers' efficiency, and each executor's own cost per job (timed on jobs that do nothing).",
    )
    pilot.add_argument("--users", type=int, default=4, help="users a population (default 4)")
    pilot.add_argument("--population", default="all", help="as pilot's --population (default all: 5 populations)")
    pilot.add_argument("--grips", type=int, default=4, help="grips (default 4)")
    pilot.add_argument("--episodes", type=int, default=15, help="episodes a session (default 15)")
    pilot.add_argument("--repeats", type=int, default=2, help="runs of the pilot on each executor (default 2)")
    pilot.add_argument("--workers", type=_int_list, default=(1, 2), metavar="N,N", help="worker counts (default 1,2)")
    pilot.set_defaults(handler=_bench_pilot)


def _bench_pilot(args: argparse.Namespace) -> int:
    import json

    from ..engine.bench.pilot import bench_pilot

    if args.repeats < 1:
        raise CommandError(f"--repeats {args.repeats}: expected at least 1")
    try:
        result = bench_pilot(users=args.users, episodes=args.episodes, grips=args.grips, population=args.population,
                             repeats=args.repeats, workers=args.workers)
    except ValueError as error:
        raise CommandError(str(error)) from None
    print(json.dumps(result, indent=2))
    return 0


def _bench_tui(args: argparse.Namespace) -> int:
    import json

    from .bench import bench_tui, parse_size

    try:
        size = parse_size(args.size)
        result = bench_tui(steps=args.steps, step_seconds=args.step_seconds, size=size, agent=args.agent, seed=args.seed,
                           color_system="256" if args.colors == "256" else "truecolor",
                           threaded_plots=args.plots == "thread")
    except ValueError as error:
        raise CommandError(str(error)) from None
    print(json.dumps(result, indent=2))
    return 0


def _bench_tracker(args: argparse.Namespace) -> int:
    import json

    from ..engine.sensor.models import ModelError
    from ..engine.bench.tracker import bench_tracker

    try:
        result = bench_tracker(args.frames, args.detect_frames, args.image, args.cpu_seconds, args.model)
    except (ValueError, ModelError, ImportError) as error:
        raise CommandError(str(error)) from None
    print(json.dumps(result, indent=2))
    return 0


def _bench_sensor(args: argparse.Namespace) -> int:
    import json

    from ..engine.bench.sensor import bench_sensor, cue_table, write_tracker_fields
    from ..engine.sensor.models import ModelError

    for option, value, least in (("--frames", args.frames, 50), ("--users", args.users, 2), ("--repeats", args.repeats, 2)):
        if value < least:
            raise CommandError(f"{option} {value}: expected at least {least}")
    if not 0 < args.amplitude <= 0.5:
        raise CommandError(f"--amplitude {args.amplitude}: expected more than 0 and at most 0.5 (inter-ocular distances)")
    try:
        result = bench_sensor(args.frames, args.users, args.amplitude, args.repeats, args.seed, args.model)
        if args.write_model:
            write_tracker_fields(result, args.write_model)
    except (ValueError, ModelError, ImportError, OSError) as error:
        raise CommandError(str(error)) from None
    print(json.dumps(result, indent=2) if args.json else "\n".join(cue_table(result)))
    return 0


# --- landmarks and models (the face tracker) --------------------------------


def _landmarks(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from ..engine.sensor.camera import CameraError
    from ..engine.sensor.models import ModelError
    from ..engine.sensor.tracker import TrackerConfig, draw_points, landmarks_in_file

    draw = None if args.draw is None else _draw_target(args.draw, args.source)  # before the tracker's work
    frames, times, last = [], [], None
    try:
        for result in landmarks_in_file(args.source, TrackerConfig(model_path=args.model), progress=True):
            times.append(result.detect_ms)
            points = None if result.points is None else np.round(result.points, 2).tolist()
            frames.append({"frame": result.frame, "present": points is not None, "points": points, "detect_ms": round(result.detect_ms, 3)})
            if args.draw and (result.points is not None or last is None):
                last = (result.image, result.points)
            if not args.json:
                where = " ".join(f"{x:.1f},{y:.1f}" for x, y in points) if points else ""
                print(f"frame {result.frame}: {'face' if points else 'no face'} {where}".rstrip())
    except (CameraError, ModelError, ImportError) as error:
        raise CommandError(str(error)) from None
    if not frames:
        raise CommandError(f"no frames in {args.source!r}: expected an image or a video with at least one frame")
    summary = {"median": round(float(np.median(times)), 3), "p95": round(float(np.percentile(times, 95)), 3)}
    if args.json:
        print(json.dumps({"source": args.source, "frames": frames, "detect_ms": summary}))
    else:
        present = sum(f["present"] for f in frames)
        print(f"{present}/{len(frames)} frames with a face; detection {summary['median']} ms median, {summary['p95']} ms p95")
    if draw is not None:
        _write_private_image(draw, draw_points(*last), option="--draw")
        print(f"drew the points on {draw} (readable by you only: a face is biometric data)", file=sys.stderr)
    return 0


#: What OpenCV writes without optional codecs, by suffix.
IMAGE_WRITE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def _draw_target(draw: str, source: str) -> Path:
    """``--draw``'s path, refused up front when it cannot be an image of its
    own: a folder, a suffix OpenCV does not write, or the input itself."""
    path = Path(draw)
    if path.is_dir():
        raise CommandError(f"--draw {draw}: is a folder; expected an image file to write, e.g. out.png")
    if path.suffix.lower() not in IMAGE_WRITE_SUFFIXES:
        raise CommandError(f"--draw {draw}: {path.suffix or 'no suffix'} is not an image format; expected "
                           f"one of {', '.join(IMAGE_WRITE_SUFFIXES)}")
    if path.exists() and Path(source).exists() and os.path.samefile(path, source):
        raise CommandError(f"--draw {draw}: is the input; expected another file, so the photo is not overwritten")
    return path


def _write_private_image(path: Path, image, option: str) -> None:
    """An image of a face, created owner-only (0600) like the session records."""
    import cv2

    ok, encoded = cv2.imencode(path.suffix.lower(), image)
    if not ok:
        raise CommandError(f"{option} {path}: OpenCV could not encode a {path.suffix} image")
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o600)  # a file that was there keeps no wider mode
            f.write(encoded.tobytes())
    except OSError as error:
        raise CommandError(f"{option} {path}: cannot write it ({error.strerror or error})") from None


def _models_install(args: argparse.Namespace) -> int:
    from ..engine.sensor import models

    before = models.installed()
    try:
        info = models.install(args.model, force=args.force, official=not args.offline, progress=not args.quiet)
    except models.ModelError as error:
        raise CommandError(str(error)) from None
    kept = args.model is None and not args.force and before == info
    print(f"{'already installed' if kept else 'installed'} {info.path} ({info.source}: {info.origin}; sha256 {info.sha256[:16]}...)")
    if kept:
        print("'facevalue models install --force' replaces it")
    return 0


def _models_info(args: argparse.Namespace) -> int:
    import json
    from dataclasses import asdict

    from ..engine.sensor import models

    info = models.installed()
    if args.json:
        print(json.dumps(asdict(info) if info else {"path": None, "cache_dir": str(models.cache_dir())}, indent=2))
    elif info is None:
        print(f"no face model installed in {models.cache_dir()}; 'facevalue models install' installs one (so does first use)")
    else:
        print(f"bundle:    {info.path}\nsource:    {info.source}\norigin:    {info.origin}")
        print(f"sha256:    {info.sha256}\nsize:      {info.size} bytes\ninstalled: {info.installed_at}")
        if info.notes:
            print(f"notes:     {info.notes}")
    return 0 if info else 1


def _add_face(sub: argparse._SubParsersAction) -> None:
    landmarks = sub.add_parser(
        "landmarks",
        help="68 face landmarks from an image or video",
        description="Per frame: whether there is a face and its 68 iBUG points in pixels; then the "
        "median and p95 detection time. Images never leave the machine.",
    )
    landmarks.add_argument("source", metavar="IMAGE_OR_VIDEO")
    landmarks.add_argument("--json", action="store_true", help="one JSON object on stdout")
    landmarks.add_argument("--draw", metavar="OUT.png", help="write the image (a video's last face) with the points drawn")
    landmarks.add_argument("--model", metavar="PATH", help="a face_landmarker.task bundle (default: the installed one)")
    landmarks.set_defaults(handler=_landmarks)

    models = sub.add_parser("models", help="install or inspect the face-landmark model", description="The face_landmarker.task bundle in the user cache directory.")
    which = models.add_subparsers(dest="models", metavar="ACTION", required=True)
    install = which.add_parser(
        "install",
        help="install a verified bundle",
        description="Installs from --model PATH if given; else the official download (SHA-256 checked), "
        "else a build from the mediapipe 0.10.21 wheel on the package registry.",
    )
    install.add_argument("--model", metavar="PATH", help="a face_landmarker.task bundle to install")
    install.add_argument("--force", action="store_true", help="replace the installed bundle")
    install.add_argument("--offline", action="store_true", help="skip the official download: build from the package registry")
    install.add_argument("--quiet", action="store_true", help="no progress bar")
    install.set_defaults(handler=_models_install)
    info = which.add_parser("info", help="which bundle is in use and where it came from")
    info.add_argument("--json", action="store_true")
    info.set_defaults(handler=_models_info)


# --- run (the app) -----------------------------------------------------------


def _add_run(sub: argparse._SubParsersAction) -> None:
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
                     help="face-sarsa, task-sarsa, face-ac, task-ac, or blind (one of them at random, not from --seed; "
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
    run.add_argument("--population", default="default",
                     help="simulated users: default (messy faces), clean, quick, slow, annoyed, faint, leading, "
                     "lagging or restless")
    run.add_argument("--variant", default="tuned", help=VARIANT_HELP)
    run.add_argument("--sensor", default="landmarks",
                     help="with --user simulated: how its face is seen, landmarks (its points as they are; the "
                          "default) or tracker (rendered as a webcam image of a real face and read by the camera "
                          "thread and MediaPipe, as yours would be; the face panel shows what MediaPipe found)")
    run.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from ..engine.run.live_config import RunConfig, agent_for, build_agent, parse_camera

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
    from .app import FaceValueApp

    app = FaceValueApp(config, parts=parts)
    app.run()
    for line in app.live.outcome().lines():
        print(line)
    return app.return_code or 0


# --- pilot and report ----------------------------------------------------------


def _grip_list(text: str) -> tuple[int, ...]:
    """``--grips 2,4,8``: 1 to 9 each, the grips ``facevalue run`` can show (one digit each)."""
    values = _int_list(text)
    if max(values) > 9:
        raise argparse.ArgumentTypeError(f"{text!r}: expected 1 to 9 grips each, as facevalue run has "
                                         "(one digit per grip on screen)")
    return values


def _int_list(text: str) -> tuple[int, ...]:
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


def _add_pilot(sub: argparse._SubParsersAction) -> None:
    from ..engine.experiments.catalog import EXPERIMENTS

    pilot = sub.add_parser(
        "pilot",
        help="scripted experiments with simulated users",
        description="Runs one of the thesis' experiments headless: in each setting the face-valuing "
        "agent and the task-feature agent (and the oracle, a calibration that is told whether its "
        "grip is right) each work with the same simulated users, compared by a paired two-tailed "
        "t-test. Deterministic from --seed whatever the number of workers. "
        + "; ".join(f"{name}: {e.summary}" for name, e in EXPERIMENTS.items()) + ".",
    )
    pilot.add_argument("experiment", metavar="EXPERIMENT", choices=list(EXPERIMENTS),
                       help=f"one of {', '.join(EXPERIMENTS)}")
    pilot.add_argument("--users", type=int, default=20, help="simulated users, the same for every agent (default 20)")
    pilot.add_argument("--episodes", type=int, default=15, help="episodes per session (default 15)")
    pilot.add_argument("--seed", type=int, default=0, help="seed of every random draw (default 0)")
    pilot.add_argument("--population", default="default", metavar="NAME[,NAME]",
                       help="simulated users: default (messy faces), clean, quick, slow, annoyed, faint, leading, "
                       "lagging or restless (README, 'The simulated users'); several separated by commas, or all "
                       "(every one but clean): each is reported, and all of their users pooled"),
    pilot.add_argument("--variant", default="tuned", help=VARIANT_HELP)
    pilot.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="changes",
                       help="change one of the face agents' settings, e.g. wait_steps=0, sarsa.lam=0.9, "
                       "face.tiling=points (repeatable; for ablations)")
    pilot.add_argument("--workers", type=int, default=None, metavar="N", help="processes (default: every core; 1: serial)")
    _add_executor_options(pilot)
    pilot.add_argument("--out", metavar="DIR", help="write results.json, a CSV per setting and PNG figures here")
    pilot.add_argument("--json", action="store_true", help="print the results as JSON on stdout (and nothing else)")
    pilot.add_argument("--record", action="store_true", help="write every session as a record in --sessions-dir")
    pilot.add_argument("--sessions-dir", default="sessions", metavar="DIR", help="where records go (default ./sessions)")
    pilot.add_argument("--grips", type=_grip_list, metavar="N,N", help="grips per setting, 1 to 9 (default 2,4,8)")
    pilot.add_argument("--objects", type=_int_list, metavar="N,N",
                       help="objects per setting, grid only (default 2,4,8)")
    pilot.add_argument("--max-steps", type=int, default=500, metavar="N",
                       help="steps after which an episode is cut off, counted as truncated (default 500)")
    pilot.add_argument("--no-plot", action="store_true", help="no plots on the terminal")
    pilot.add_argument("--no-oracle", action="store_true",
                       help="leave out the oracle (a calibration, never in the t-test): a third fewer sessions, "
                            "for runs that only compare the two agents")
    pilot.add_argument("--sensor", default="landmarks",
                       help="how the face agents get the face: landmarks (the simulated user's points, fast; the "
                            "default), tracker (its face rendered as a webcam image of a real face and read by "
                            "MediaPipe, as a person's would be; about 6 times slower) or tracker-model (its points "
                            "as the tracker would report them, measured by 'bench sensor'; fast); not for transfer")
    pilot.set_defaults(handler=_pilot)


def _add_executor_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--executor", default="pool", choices=("pool", "dask"),
                        help="where the sessions run: pool (default: processes on this machine) or dask (a "
                        "local Dask cluster of --workers processes, or the cluster at --scheduler)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:8786",
                        help="with --executor dask: a running Dask scheduler, whose workers run the sessions "
                        "(default: $DASK_SCHEDULER_ADDRESS, else a local cluster)")


def _open_executor(args: argparse.Namespace, stack):
    """The executor ``--workers``, ``--executor`` and ``--scheduler`` name,
    started (a Dask cluster connected) inside ``stack``."""
    from ..engine.errors import ConfigError
    from ..engine.experiments.executors import make_executor

    # SIGTERM (kill, a batch scheduler) ends the run through the executor, which stops its workers;
    # killed outright, the pool's workers and fork server were left running
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm)
    stack.callback(signal.signal, signal.SIGTERM, previous)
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


def _exit_on_sigterm(signum, frame) -> None:
    print("facevalue: stopped (SIGTERM)", file=sys.stderr)
    raise SystemExit(128 + signum)


def _writable_folder(folder: str, option: str, mode: int = 0o777) -> Path:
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


def _pilot(args: argparse.Namespace) -> int:
    import json

    from rich.console import Console

    from contextlib import ExitStack

    from ..engine.errors import ConfigError
    from ..engine.experiments.outputs import write_outputs
    from ..engine.experiments.pilot import PilotConfig, run_pilot
    from .pilot_view import progress_bar

    try:
        config = PilotConfig(
            experiment=args.experiment, users=args.users, episodes=args.episodes, seed=args.seed,
            population=args.population, variant=args.variant, grips=args.grips, objects=args.objects,
            changes=tuple(args.changes),
            max_steps=args.max_steps, record_dir=args.sessions_dir if args.record else None, sensor=args.sensor,
            calibrate=not args.no_oracle,
        )
    except ConfigError as error:  # the engine's field is this command's option
        raise CommandError(error.naming(f"--{error.field.replace('_', '-')}")) from None
    except ValueError as error:
        raise CommandError(str(error)) from None
    # before the run, not after minutes of it
    if args.out:
        _writable_folder(args.out, "--out")
    if args.record:
        _writable_folder(args.sessions_dir, "--sessions-dir", mode=0o700)
    err = Console(stderr=True)
    try:
        with ExitStack() as stack:
            executor = _open_executor(args, stack)
            with progress_bar(err, args.experiment, enabled=True) as progress:
                results = run_pilot(config, executor, progress=progress)
    except NotImplementedError as error:
        raise CommandError(f"{error}") from None
    except OSError as error:
        raise CommandError(f"cannot write a session record: {error}") from None
    written = []
    if args.out:
        try:
            written = write_outputs(results, args.out)
        except OSError as error:
            raise CommandError(f"--out {args.out}: cannot write the results ({error.strerror or error})") from None
    if args.json:
        print(json.dumps(results))
        return 0
    out = _console()
    _print_pilot(out, results, plot=not args.no_plot)
    sessions = sum(s["users"] * len(s["agents"]) for s in results["settings"] if s.get("population") != "pooled")
    out.print(f"{sessions} "
              f"sessions in {results['elapsed_seconds']:.1f} s on {results['workers']} "
              f"worker{'s' if results['workers'] != 1 else ''} ({results['cpu_seconds']:.1f} s of CPU)")
    if written:
        out.print(f"wrote {len(written)} files in {args.out}: results.json, "
                  f"{sum(p.suffix == '.csv' for p in written)} CSV, {sum(p.suffix == '.png' for p in written)} PNG")
    if results["records"]:
        out.print(f"recorded {len(results['records'])} sessions in {args.sessions_dir}")
    elif not args.record:
        out.print("[dim]not recorded: --record writes each session to --sessions-dir for facevalue report[/dim]")
    return 0


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    sweep = sub.add_parser(
        "sweep",
        help="choose the face agents' settings by an Optuna search",
        description="'facevalue sweep SPEC.toml' searches the face agents' --set keys over the ranges and "
        "choices in SPEC.toml (README, 'Settings chosen by a sweep'); each trial runs the spec's pilot once per "
        "seed and is scored by its worst population: the face agent's paired difference from the task agent in "
        "steps, relative to the task agent's, with presses a constraint (no population worse) or a second "
        "objective. The study lives in --storage (default: sweep.sqlite in --out); a sweep killed and run "
        "again goes on where it stopped. Every trial's results.json is kept in --out/trials/. "
        "'facevalue sweep report DIR' prints the best trials and each key's importance, and writes "
        "DIR/history.png.",
    )
    sweep.add_argument("spec", metavar="SPEC.toml|report", help="a sweep spec, or 'report' and a sweep's folder")
    sweep.add_argument("folder", metavar="DIR", nargs="?", help="with report: the sweep's --out folder")
    sweep.add_argument("--out", metavar="DIR", help="where the study, sweep.json and trials/ go (default: "
                       "sweeps/SPEC, SPEC's name without .toml)")
    sweep.add_argument("--storage", metavar="URL", help="an SQLAlchemy URL of the study's storage, shared by "
                       "sweeps on several machines (default: sqlite:///DIR/sweep.sqlite)")
    sweep.add_argument("--trials", type=int, metavar="N", help="trials to complete (default: the spec's)")
    sweep.add_argument("--workers", type=int, default=None, metavar="N", help="processes (default: every core; 1: serial)")
    _add_executor_options(sweep)
    sweep.add_argument("--json", action="store_true", help="with report: the summary as JSON on stdout")
    sweep.set_defaults(handler=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    import dataclasses
    from contextlib import ExitStack

    from ..engine.experiments.sweep import read_spec, run_sweep
    from .sweep_view import SweepDisplay

    if args.spec == "report":
        return _sweep_report(args)
    if args.folder:
        raise CommandError(f"{args.folder}: expected one SPEC.toml, or 'report DIR'")
    if args.json:
        raise CommandError("--json: is the report's; expected 'facevalue sweep report DIR --json'")
    try:
        spec = read_spec(args.spec)
    except ValueError as error:
        raise CommandError(str(error)) from None
    if args.trials is not None:
        if args.trials < 1:
            raise CommandError(f"--trials {args.trials}: expected at least 1")
        spec = dataclasses.replace(spec, trials=args.trials)
    out = _writable_folder(args.out or str(Path("sweeps") / Path(args.spec).stem), "--out")
    from rich.console import Console

    err = Console(stderr=True, highlight=False)
    try:
        with ExitStack() as stack:
            executor = _open_executor(args, stack)
            with SweepDisplay(err) as display:
                summary = run_sweep(spec, out, executor, storage=args.storage, progress=display)
    except ValueError as error:  # a study of another spec, a storage URL SQLAlchemy does not take
        raise CommandError(str(error)) from None
    _print_sweep(summary, out)
    return 0


def _sweep_report(args: argparse.Namespace) -> int:
    import json

    from ..engine.experiments.sweep import summarise

    if not args.folder:
        raise CommandError("report: expected the sweep's folder, e.g. facevalue sweep report sweeps/SPEC")
    try:
        summary = summarise(args.folder)
    except ValueError as error:
        raise CommandError(str(error)) from None
    if args.json:
        print(json.dumps(summary))
        return 0
    _print_sweep(summary, Path(args.folder))
    return 0


def _print_sweep(summary: dict, out: Path) -> None:
    from ..engine.experiments.sweep import write_history
    from .sweep_view import best_table, importance_table

    console = _console()
    states = summary["trials"]
    console.print(f"{summary['study']}: {states['complete']} of {summary['target']} trials complete"
                  + "".join(f", {states[s]} {s}" for s in ("running", "fail", "pruned") if states.get(s)))
    console.print(best_table(summary))
    console.print(importance_table(summary))
    if summary["history"]:
        console.print(f"wrote {write_history(summary, out / 'history.png')}", soft_wrap=True)  # a path, whole
    if summary["best"]:
        spec, best = summary["spec"], summary["best"][0]
        grips = "" if spec["grips"] is None else f" --grips {','.join(map(str, spec['grips']))}"
        console.print("check the best on seeds the sweep did not use, e.g.:\n  facevalue pilot "
                      f"{spec['experiment']} --population {spec['population']}{grips} --users {spec['users']} "
                      f"--episodes {spec['episodes']} --variant {spec['variant']} --seed 0 "
                      + " ".join(f"--set {c}" for c in best["changes"]), highlight=False, soft_wrap=True)


def _console():
    """stdout; 120 columns when it is not a terminal (rich would use 80)."""
    import os

    from rich.console import Console

    console = Console(highlight=False)
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console = Console(highlight=False, width=120)
    return console


def _add_report(sub: argparse._SubParsersAction) -> None:
    report = sub.add_parser(
        "report",
        help="summarise recorded sessions",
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

    from ..engine.experiments.results import read_results
    from ..engine.run.record import find_sessions, read_session
    from .pilot_view import episode_table, report_plot, report_table, session_summary

    err = Console(stderr=True, highlight=False)
    pilots, pilot_paths, found = [], [], {}  # a path named twice (or a file and its folder) is read once
    try:
        for given in args.paths:
            if Path(given, "results.json").is_file() and not any(Path(given).glob("*.jsonl")):
                pilots.append(read_results(given))  # a pilot's --out folder
                pilot_paths.append(Path(given, "results.json"))
                continue
            for path in find_sessions(given):
                found.setdefault(path.resolve(), path)
    except ValueError as error:
        raise CommandError(str(error)) from None
    if pilots and not (args.json and found):  # with sessions too, the JSON holds both
        _report_pilots(pilots, pilot_paths, json_out=args.json, plot=not args.no_plot)
        if not found:
            return 0
    paths = list(found.values())
    records, failed = [], []
    for path in paths:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the reader's problems are printed below, once each
            try:
                record = read_session(path)
            except (ValueError, OSError) as error:
                failed.append(str(error))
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
        print(json.dumps({"sessions": summaries, "skipped": failed, **({"pilots": pilots} if pilots else {})}))
        return 0
    out = _console()
    if len(records) == 1:
        out.print(episode_table(records[0]))
    out.print(report_table(summaries, width=out.width))
    if not args.no_plot and any(s["steps"] for s in summaries):
        print(report_plot(summaries, width=out.width, color=out.is_terminal))
    return 0


def _print_pilot(out, results: dict, plot: bool) -> None:
    """A pilot's table and, with ``plot``, its plots: after the run, and again in report."""
    from .pilot_view import pilot_plots, pilot_table

    out.print(pilot_table(results, out.width))
    if plot:
        print(pilot_plots(results, width=out.width, color=out.is_terminal))


def _report_pilots(pilots: list[dict], paths: list[Path], json_out: bool, plot: bool) -> None:
    import json

    if json_out:
        print(json.dumps(pilots[0] if len(pilots) == 1 else pilots))
        return
    out = _console()
    for results, path in zip(pilots, paths):
        try:
            _print_pilot(out, results, plot)
        except (KeyError, IndexError, TypeError, ValueError) as error:  # cut short or edited by hand
            raise CommandError(f"{path}: not a whole pilot's results ({type(error).__name__}: {error}); "
                               "expected what facevalue pilot --out writes") from None


# --- replay (tui/replay_app.py) ----------------------------------------------------


def _add_replay(sub: argparse._SubParsersAction) -> None:
    replay = sub.add_parser(
        "replay",
        help="a recorded session, shown again in the terminal",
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
                        help="times the recorded pace, 0.1 to 1000 (default 1; 10: ten times faster)")
    replay.add_argument("--episode", type=int, metavar="N", help="start at episode N (from 1)")
    replay.add_argument("--paused", action="store_true", help="start paused")
    replay.set_defaults(handler=_replay)


def _replay(args: argparse.Namespace) -> int:
    import math
    import warnings

    from ..engine.run.record import read_session
    from .replay_run import Replay

    if not (math.isfinite(args.speed) and 0.1 <= args.speed <= 1000):
        raise CommandError(f"--speed {args.speed:g}: expected 0.1 to 1000 (1: the recorded pace)")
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
    from .replay_app import ReplayApp

    app = ReplayApp(replay, speed=args.speed, playing=not args.paused, start=start)
    app.run()
    for problem in replay.record.problems:  # shown in the app too; here they stay on the terminal
        print(f"warning: {problem}", file=sys.stderr)
    return app.return_code or 0


# --- study and sessions (tui/study.py) -------------------------------------------


def _add_study(sub: argparse._SubParsersAction) -> None:
    from .study import add_sessions, add_study

    add_study(sub)
    add_sessions(sub)


def _study_errors(handler):
    """A study command's ``StudyError`` is this command line's one-line error."""
    def run(args: argparse.Namespace) -> int:
        from ..engine.study import StudyError

        try:
            return handler(args)
        except StudyError as error:
            raise CommandError(str(error)) from None
    return run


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

    _add_run(sub)
    _add_pilot(sub)
    _add_report(sub)
    _add_replay(sub)
    _add_study(sub)
    _add_sweep(sub)
    _add_face(sub)
    _add_bench(sub)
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


def _os_error(error: OSError) -> str:
    """``error`` as one line, its file named (a long name shortened)."""
    name = "" if error.filename is None else str(error.filename)
    if len(name) > 80:
        name = f"{name[:40]}…{name[-20:]} ({len(name)} characters)"
    what = error.strerror or str(error)
    return f"{name}: {what}" if name else what


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parse(parser, sys.argv[1:] if argv is None else list(argv))
    try:
        return _study_errors(args.handler)(args) or 0
    except CommandError as error:
        print(f"facevalue: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a path the system refused (too long, unreadable): one line, not a traceback
        print(f"facevalue: {_os_error(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("facevalue: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
