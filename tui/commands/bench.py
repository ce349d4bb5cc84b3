"""``facevalue bench``: learner, tracker, sensor, tui, pilot and env; each prints
what it measured (JSON, or the sensor's table)."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from . import COMMANDS
from ..console import CommandError, count_help, int_list

#: bench sensor's counts: fewer frames, users or repeats than these measure nothing steady.
SENSOR_COUNTS = {"frames": (50, 100_000), "users": (2, 10_000), "repeats": (2, 1_000)}


def add(sub: argparse._SubParsersAction) -> None:
    from ...engine.names import AGENTS
    from ...engine.world.populations import ALL, POPULATIONS

    bench = sub.add_parser("bench", help=COMMANDS["bench"].help, description="Benchmarks; each prints JSON, but sensor, which prints a table (JSON with --json).")
    which = bench.add_subparsers(dest="bench", metavar="WHAT", required=True)
    learner = which.add_parser(
        "learner",
        help="steps/s of each learner, features included",
        description="Steps per second of face-sarsa, face-ac, task-sarsa and task-ac, "
        "including feature construction from a 68-point face.",
    )
    learner.add_argument("--steps", type=int, default=20000, help="steps timed per agent (default 20000)")
    learner.add_argument("--grips", type=int, default=8, metavar="N",
                         help=count_help("grips", "grips in the task", "8: 10 actions"))
    learner.add_argument("--seed", type=int, default=0, help="seed of the faces, presses and agents (default 0)")
    learner.set_defaults(handler=_bench_learner)
    tracker = which.add_parser(
        "tracker",
        help="ms per frame of the face tracker",
        description="Median and p95 ms per 640x480 frame for FaceLandmarker (VIDEO mode) and for "
        "frame -> 68 points -> 9201 face features, memory over the run, and the camera reader "
        "thread's CPU share at 30 fps.",
    )
    tracker.add_argument("--frames", type=int, default=None, metavar="N",
                         help=count_help("frames", "frames through the whole path", "10000; 500 with --modalities"))
    tracker.add_argument("--detect-frames", type=int, default=2000, metavar="N",
                         help=count_help("detect_frames", "frames timed for detect_for_video alone", 2000))
    tracker.add_argument("--image", metavar="PATH", help="photo of a face (default: scikit-image's astronaut)")
    tracker.add_argument("--cpu-seconds", type=float, default=5.0, help="seconds the 30 fps reader is watched (default 5)")
    tracker.add_argument("--model", metavar="PATH", help="a face_landmarker.task bundle (default: the installed one)")
    tracker.add_argument("--modalities", metavar="LIST",
                         help="instead, the camera worker's ms a frame sensing these (comma-separated: face, head, gaze, "
                              "motion, pose, hands), each reader's share, over --frames frames (default 500 then)")
    tracker.add_argument("--body-period", type=float, default=None, metavar="SECONDS",
                         help="with --modalities: seconds of video between two runs of the pose and hands readers, "
                              "their reading held between (default 0.1: one 30 fps frame in three; 0: every frame)")
    tracker.add_argument("--json", action="store_true", help="print JSON (what the tracker bench always prints)")
    tracker.set_defaults(handler=_bench_tracker)
    sensor = which.add_parser(
        "sensor",
        help="the simulated webcam: ms per rendered frame, and the share of each cue MediaPipe recovers",
        description="Median and p95 ms per 640x480 frame of the face renderer (--sensor tracker's webcam, "
        "camera nuisances included) and of render + FaceLandmarker; then, per action unit, the share of a "
        "simulated cue's displacement that MediaPipe reports from the rendered image (negative: the wrong "
        "way) and the residual; then the tracker's error about that in sessions with head motion, its lag "
        "and main patterns (the model --sensor tracker-model runs on); then, per modality beyond the 68 points, "
        "the share of each rendered cue its reader recovers (channels: head nod, shake, turn and lean; face "
        "motion per action unit; gaze on the attention bundle). A table, or JSON with --json.",
    )
    sensor.add_argument("--frames", type=int, default=500, metavar="N",
                        help=count_help("frames", "frames rendered and timed per photo", 500, SENSOR_COUNTS))
    sensor.add_argument("--users", type=int, default=8, metavar="N",
                        help=count_help("users", "default-population users whose cues are measured", 8, SENSOR_COUNTS))
    sensor.add_argument("--amplitude", type=float, default=0.06,
                        help="size of each cue: its main point's movement in inter-ocular distances (default 0.06)")
    sensor.add_argument("--repeats", type=int, default=8, metavar="N",
                        help=count_help("repeats", "times each cue is shown to each user's webcam", 8, SENSOR_COUNTS))
    sensor.add_argument("--seed", type=int, default=0, help="seed of the users (default 0)")
    sensor.add_argument("--model", metavar="PATH", help="a face_landmarker.task bundle (default: the installed one)")
    sensor.add_argument("--json", action="store_true", help="print JSON (with the tracker's field per unit) instead of the table")
    sensor.add_argument("--write-model", metavar="FILE",
                        help="also write the measured tracker model as a Python module (what --sensor tracker-model "
                             "runs on: engine/sensor/tracker_fields.py)")
    sensor.set_defaults(handler=_bench_sensor, count_ranges=SENSOR_COUNTS)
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
    tui.add_argument("--agent", default="face-sarsa", help=f"agent: {', '.join(AGENTS)} (default face-sarsa)")
    tui.add_argument("--seed", type=int, default=0)
    tui.add_argument("--colors", default="truecolor", choices=("truecolor", "256"),
                     help="colour system of the counted terminal (default truecolor: the most bytes)")
    tui.add_argument("--plots", default="thread", choices=("thread", "loop"),
                     help="build plot rows in a worker thread (default, as the app does) or on the event loop")
    tui.add_argument("--modalities", metavar="LIST", default=None,
                     help="what the app senses beside the face, as run's --modalities (comma-separated: face, head, "
                     "gaze, motion, pose, hands; the face always): the face panel shows a line for each, the simulated "
                     "user's body sensed as run --user simulated senses it (default: the face alone)")
    tui.set_defaults(handler=_bench_tui)
    pilot = which.add_parser(
        "pilot",
        help="sessions/s of the pilot with the pool and with Dask, and the overhead per job; "
        "or, with --reference, sessions per CPU-second beside an older commit",
        description="Runs the same small pilot (infinite, --population, --users, --grips) on the process pool "
        "and on a local Dask cluster at each of --workers; prints sessions per second, sessions per CPU-second, "
        "the workers' efficiency, and each executor's own cost per job (timed on jobs that do nothing). "
        "With --reference COMMIT: runs `facevalue pilot infinite` on one worker, this code and COMMIT's "
        "(from a git worktree, on this Python) in alternation, and prints each one's sessions per CPU-second "
        "(median of --repeats), their ratio, and whether both wrote the same results.json, timings aside.",
    )
    pilot.add_argument("--reference", metavar="COMMIT",
                       help="an older commit of this checkout to measure side by side (defaults then: "
                       "--users 20 --population default --repeats 3)")
    pilot.add_argument("--users", type=int, default=None, metavar="N",
                       help=count_help("users", "users a population", "4; 20 with --reference"))
    pilot.add_argument("--population", default=None, help=f"as pilot's --population (default {ALL}: "
                       f"{sum(p.in_all for p in POPULATIONS.values())} populations; default with --reference)")
    pilot.add_argument("--grips", type=int, default=4, metavar="N", help=count_help("grips", "grips", 4))
    pilot.add_argument("--episodes", type=int, default=15, metavar="N",
                       help=count_help("episodes", "episodes a session", 15))
    pilot.add_argument("--repeats", type=int, default=None, metavar="N",
                       help=count_help("repeats", "runs of the pilot on each executor (each side)",
                                       "2; 3 with --reference"))
    pilot.add_argument("--workers", type=int_list, default=(1, 2), metavar="N,N",
                       help=count_help("workers", "worker counts, each", "1,2"))
    pilot.set_defaults(handler=_bench_pilot)
    env = which.add_parser(
        "env",
        help="env-steps/s of FaceValuing-v0: one env, and N in SyncVectorEnv and in the native vector env",
        description="Steps facevalue/FaceValuing-v0 (the task and its simulated user, no agent) with the same "
        "random actions: one env made by gymnasium.make, then --envs of them in SyncVectorEnv and in the native "
        "vector env (make_vec(..., vectorization_mode='vector_entry_point')); prints each one's env-steps per "
        "second (the median of --repeats runs) and the native vector env's ratio to the others.",
    )
    env.add_argument("--steps", type=int, default=10000, help="env-steps timed in each run (default 10000)")
    env.add_argument("--envs", type=int, default=64, help="envs in each vector env (default 64)")
    env.add_argument("--repeats", type=int, default=3, metavar="N", help=count_help("repeats", "runs of each", 3))
    env.add_argument("--seed", type=int, default=0, help="seed of the users, tasks and actions (default 0)")
    env.add_argument("--json", action="store_true", help="print JSON (as every bench does; for the issue's command)")
    env.set_defaults(handler=_bench_env)



def _measured(measure: Callable[[], dict], *refused: type[Exception],
              shown: Callable[[dict], str] | None = None) -> int:
    """Every bench's end: runs ``measure`` and prints what it measured (as
    JSON, or as ``shown`` has it); an error of a ``refused`` type is the
    command line's one-line error."""
    import json

    try:
        result = measure()
    except refused as error:
        raise CommandError(str(error)) from None
    print(json.dumps(result, indent=2) if shown is None else shown(result))
    return 0


def _at_least(option: str, value: int, least: int, why: str = "") -> None:
    if value < least:
        raise CommandError(f"{option} {value}: expected at least {least}{why}")


def _bench_learner(args: argparse.Namespace) -> int:
    from ...engine.bench.learner import bench_learner

    _at_least("--steps", args.steps, 100, " (the default, 20000, times well)")
    return _measured(lambda: bench_learner(steps=args.steps, grips=args.grips, seed=args.seed))


def _bench_env(args: argparse.Namespace) -> int:
    from ...engine.bench.env import bench_env

    _at_least("--envs", args.envs, 1)
    _at_least("--steps", args.steps, args.envs, " (--envs: a vector step's worth)")
    return _measured(lambda: bench_env(steps=args.steps, envs=args.envs, repeats=args.repeats, seed=args.seed))


def _bench_pilot(args: argparse.Namespace) -> int:
    from ...engine.bench.pilot import bench_pilot
    from ...engine.world.populations import ALL

    if args.reference is not None:
        from ...engine.bench.pilot_reference import bench_pilot_reference

        return _measured(lambda: bench_pilot_reference(
            args.reference, users=args.users or 20, episodes=args.episodes, grips=args.grips,
            population=args.population or "default", repeats=args.repeats or 3), ValueError)
    return _measured(lambda: bench_pilot(users=args.users or 4, episodes=args.episodes, grips=args.grips,
                                         population=args.population or ALL, repeats=args.repeats or 2,
                                         workers=args.workers),
                     ValueError)


def _bench_tui(args: argparse.Namespace) -> int:
    from ..bench import bench_tui, parse_size

    return _measured(lambda: bench_tui(steps=args.steps, step_seconds=args.step_seconds, size=parse_size(args.size),
                                       agent=args.agent, seed=args.seed,
                                       color_system="256" if args.colors == "256" else "truecolor",
                                       threaded_plots=args.plots == "thread", modalities=args.modalities),
                     ValueError)


def _bench_tracker(args: argparse.Namespace) -> int:
    from ...engine.bench.tracker import bench_modalities, bench_tracker
    from ...engine.sensor.modalities import parse_modalities
    from ...engine.sensor.models import ModelError

    if args.modalities is not None:
        try:
            modalities = parse_modalities(args.modalities)
        except ValueError as error:
            raise CommandError(f"--modalities {args.modalities}: {error}") from None
        return _measured(lambda: bench_modalities(modalities, args.frames or 500, args.image, args.model, args.body_period),
                         ValueError, ModelError, ImportError)
    if args.body_period is not None:
        raise CommandError("--body-period: only with --modalities (the camera worker's readers)")
    frames = 10000 if args.frames is None else args.frames
    return _measured(lambda: bench_tracker(frames, args.detect_frames, args.image, args.cpu_seconds, args.model),
                     ValueError, ModelError, ImportError)


def _bench_sensor(args: argparse.Namespace) -> int:
    from ...engine.bench.sensor import bench_sensor, cue_table, write_tracker_fields
    from ...engine.sensor.models import ModelError

    if not 0 < args.amplitude <= 0.5:
        raise CommandError(f"--amplitude {args.amplitude}: expected more than 0 and at most 0.5 (inter-ocular distances)")

    def measure() -> dict:
        result = bench_sensor(args.frames, args.users, args.amplitude, args.repeats, args.seed, args.model)
        if args.write_model:
            write_tracker_fields(result, args.write_model)
        return result

    return _measured(measure, ValueError, ModelError, ImportError, OSError,
                     shown=None if args.json else lambda result: "\n".join(cue_table(result)))
