"""``facevalue bench tui``: the app's speed and what it sends to the terminal.

The app runs for real (its own 0.3 s timer, its camera worker fed by a
stand-in camera at 30 fps, a simulated user, a session record in a
temporary folder) on a driver that is a terminal in every respect but one:
what the app writes is counted, not shown. Reported:

- ``step_ms``: from the start of an agent step (the timer firing) to the end
  of the last screen update it caused: the engine's tick, the widget
  updates, the plots' rebuild, the compositor and the write, and the wait
  for Textual's next frame (it paints at most 60 times a second);
- ``step_cpu_ms``: the CPU time the whole process used over that span (the
  loop, the plot-building thread, the camera thread): what a step costs
  whatever else the machine is doing;
- ``tick_ms``: the part on the event loop (tick plus widget updates, the
  value plot's step drawn in among them; a plot's full rebuild, at a page
  turn, wider axes or an episode's end, is made in a thread);
- ``loop_block_ms``: how late a 10 ms probe timer fired: the longest the
  event loop was kept busy;
- ``bytes_per_second`` written to the terminal while stepping, and per step.
"""

from __future__ import annotations

import asyncio
import dataclasses
import os
import signal
import tempfile
import time

import numpy as np


def parse_size(text: str) -> tuple[int, int]:
    from .panels import MIN_HEIGHT, MIN_WIDTH

    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size {text!r}: expected WIDTHxHEIGHT, e.g. 120x40") from None
    if width < MIN_WIDTH or height < MIN_HEIGHT:  # below it the app shows a notice alone and waits: no steps
        raise ValueError(f"--size {text}: expected at least {MIN_WIDTH}x{MIN_HEIGHT}, the smallest terminal the "
                         "app runs in")
    return width, height


def _stand_in_faces(seed: int, n: int = 90):
    from ..engine.world.populations import make_user
    from ..engine.world.users.face import head_pose

    rng = np.random.default_rng(seed)
    neutral = make_user("clean", 1, seed).neutral
    faces = [head_pose(neutral, (320 + rng.normal(0, 2), 240 + rng.normal(0, 2)), 60.0, rng.normal(0, 0.01))
             + rng.normal(0, 0.8, (68, 2)) for _ in range(n)]
    return lambda i: faces[i % n]


def _summary(values: list[float]) -> dict:
    a = np.asarray(values, dtype=float) * 1000.0
    return {"median": round(float(np.median(a)), 3), "p95": round(float(np.percentile(a, 95)), 3),
            "max": round(float(a.max()), 3)}


def bench_tui(steps: int = 200, step_seconds: float = 0.3, size: tuple[int, int] = (120, 40),
              agent: str = "face-sarsa", seed: int = 0, warmup: int = 5,
              color_system: str = "truecolor", threaded_plots: bool = True,
              modalities: str | None = None) -> dict:
    """``modalities``: as ``run --modalities`` (``"face,head,gaze"``: the face
    panel shows a line for each beyond the face, the simulated user's body
    sensed as ``run --user simulated`` senses it); ``None``: the face alone."""
    from ..engine.run.live_config import RunConfig

    if steps < 10:
        raise ValueError(f"--steps {steps}: expected at least 10")
    # refused as run refuses it (an unknown modality, one without the face), before the app is built
    config = RunConfig(user="simulated", agent=agent, episodes=100_000, seed=seed, step_seconds=step_seconds,
                       modalities=modalities)
    # The colour system decides how long each escape sequence is; fix it
    # before Textual reads it (truecolor: the most bytes).
    os.environ["TEXTUAL_COLOR_SYSTEM"] = color_system
    from textual.drivers.headless_driver import HeadlessDriver

    from ..engine.bench.machine import machine
    from ..engine.sensor.face_source import StandInCamera
    from .app import FaceValueApp
    from .console import said_stopped

    class TimedApp(FaceValueApp):
        """The app, timing each step from the timer firing to the last screen
        update it caused: ``step_timer(started, displayed, tick_seconds, cpu_seconds)``."""

        step_timer = None
        _step: tuple[float, float, float] | None = None  # started, CPU then, tick seconds

        def advance(self):
            started, cpu = time.perf_counter(), time.process_time()
            step = super().advance()
            if step is not None:
                self._step = (started, cpu, time.perf_counter() - started)
            return step

        def post_display_hook(self) -> None:
            if self._step is not None and self.step_timer is not None:
                started, cpu, tick = self._step
                self.step_timer(started, time.perf_counter(), tick, time.process_time() - cpu)

    class CountingDriver(HeadlessDriver):
        """A terminal that counts what it is sent."""

        written = 0

        @property
        def is_headless(self) -> bool:
            return False

        def write(self, data: str) -> None:
            CountingDriver.written += len(data.encode("utf-8"))

    with tempfile.TemporaryDirectory() as sessions:
        config = dataclasses.replace(config, sessions_dir=sessions)
        camera = StandInCamera(_stand_in_faces(seed), fps=30.0)
        app = TimedApp(config, face_source=camera, show_start=False, driver_class=CountingDriver,
                           threaded_plots=threaded_plots)
        shown: dict[float, tuple[float, float]] = {}
        ticks: dict[float, float] = {}

        def step_timer(started: float, displayed: float, tick: float, cpu: float) -> None:
            # the last screen update a step caused wins; only --steps steps are timed, not those
            # the app takes while the pilot waits for the last to reach the screen
            if started in shown or len(shown) < steps:
                shown[started] = (displayed, cpu)
                ticks[started] = tick

        app.step_timer = step_timer
        lags: list[float] = []
        window: dict[str, float] = {}

        async def pilot(p) -> None:
            expected = [time.perf_counter() + 0.01]

            def probe() -> None:
                now = time.perf_counter()
                lags.append(max(0.0, now - expected[0]))
                expected[0] = now + 0.01

            def stepping_to(total: int) -> bool:
                # not once the app is ending (a signal, on its event loop): it takes no more steps, and the
                # app's run waits for this pilot to return
                return app.return_code is None and app.total_steps < total

            app.set_interval(0.01, probe)
            while stepping_to(warmup):
                await asyncio.sleep(0.02)
            window["bytes0"], window["t0"] = CountingDriver.written, time.perf_counter()
            lags.clear()
            shown.clear()
            ticks.clear()
            while stepping_to(warmup + steps):
                await asyncio.sleep(0.02)
            if app.return_code is not None:
                return
            await asyncio.sleep(step_seconds / 2)  # let the last step reach the screen
            window["bytes1"], window["t1"] = CountingDriver.written, time.perf_counter()
            window["frames"] = camera._index
            app.exit(0)

        started = time.perf_counter()
        app.run(size=size, auto_pilot=pilot)
        wall = time.perf_counter() - started
    if (app.return_code or 0) > 128:  # a signal ended the app (on its event loop): the bench ends as every bench does
        if app.return_code - 128 == signal.SIGINT:
            raise KeyboardInterrupt  # "facevalue: interrupted"
        raise SystemExit(said_stopped(app.return_code - 128))  # SIGTERM, SIGHUP: as console.stopping_signals
    if "t1" not in window:
        raise RuntimeError(f"the app ended (status {app.return_code}) after {app.total_steps} of the bench's "
                           f"{warmup + steps} steps")
    step_times = [displayed - start for start, (displayed, _) in shown.items()]
    step_cpu = [cpu for _, cpu in shown.values()]
    elapsed = window["t1"] - window["t0"]
    sent = window["bytes1"] - window["bytes0"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {
        "steps": len(step_times),
        "agent": agent,
        "modalities": ",".join(("face", *config.body_modalities)),
        "size": f"{size[0]}x{size[1]}",
        "step_seconds": step_seconds,
        "color_system": color_system,
        "plots_built": "in a thread" if threaded_plots else "on the event loop",
        "step_ms": _summary(step_times),
        "step_cpu_ms": _summary(step_cpu),
        "tick_ms": _summary(list(ticks.values())),
        "loop_block_ms": _summary(lags),
        "bytes_per_second": round(sent / elapsed),
        "bytes_per_step": round(sent / max(len(step_times), 1)),
        "camera_frames_posted": window["frames"],
        # issue 29's, on a quiet machine: 20 ms at 120x40 and 15 ms at 80x24 (the smallest terminal)
        "targets": {"step_ms_p95": 15 if size[0] * size[1] <= 80 * 24 else 20, "bytes_per_second": 11_000},
        "wall_seconds": round(wall, 1),
        "machine": {**machine(), "load_average_1min": None if load is None else round(load, 2)},
    }
