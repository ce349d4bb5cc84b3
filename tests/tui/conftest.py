"""Shared set-up for the app's tests: a fixed seed, no timer, a stand-in
camera or none, and records in a temporary folder under a fixed name."""

from __future__ import annotations

import numpy as np
import pytest

from tui.app import FaceValueApp
from tui.face_source import NoCamera, StandInCamera
from tui.options import RunConfig


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    # records go to ./sessions, shown relative: the same text on every run
    monkeypatch.chdir(tmp_path)


def still_face(i: int) -> np.ndarray:
    from engine.users import make_user
    from engine.users.face import head_pose

    return head_pose(make_user("clean", 3, 0).neutral, (320.0, 240.0), 60.0, 0.0)


def make_app(*, timer: bool = False, show_start: bool = True, face_source=None, **options) -> FaceValueApp:
    options.setdefault("user", "simulated")
    options.setdefault("seed", 0)
    config = RunConfig(**options)
    return FaceValueApp(config, timer=timer, show_start=show_start, face_source=face_source,
                        record_name="test.jsonl", clock=lambda: 0.0, show_timing=False)


def person_app(**options) -> FaceValueApp:
    """A person on a stand-in camera that hands over a still face 30 times a second."""
    return make_app(user="webcam", face_source=StandInCamera(still_face, fps=30), **options)


def no_camera_app(**options) -> FaceValueApp:
    return make_app(user="webcam", face_source=NoCamera("no camera at /dev/video0"), **options)


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem):
    """Runs ``async def`` tests in a fresh event loop (no asyncio plugin needed)."""
    import asyncio
    import inspect

    if inspect.iscoroutinefunction(pyfuncitem.obj):
        names = pyfuncitem._fixtureinfo.argnames
        asyncio.run(pyfuncitem.obj(**{name: pyfuncitem.funcargs[name] for name in names}))
        return True
    return None
