"""The camera thread on real video files, a missing device, and a camera
that goes away mid-session (a capture wrapper that stops delivering)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from facevalue.engine.sensor.camera import Camera, CameraConfig, CameraError, CameraStatus, open_capture
from tests.engine.face_fixtures import face_video  # noqa: F401 - a fixture

ROOT = str(Path(__file__).resolve().parents[3])
FAST = dict(watchdog_s=0.3, backoff_s=0.05, backoff_max_s=0.2)


def wait_for(predicate, limit: float = 20.0, what: str = "condition"):
    """Polls until ``predicate()`` is truthy; a generous deadline, not a
    speed requirement: it only keeps a broken build from hanging."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    raise AssertionError(f"gave up waiting for {what}")


def test_cv2_imports_headless():
    # A subprocess, so the import is a fresh one, as on a user's machine.
    code = "import cv2; info = cv2.getBuildInformation(); print([l.split(':', 1)[1].strip() for l in info.splitlines() if l.strip().startswith('GUI:')][0])"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "NONE", (
        f"cv2 is a GUI build ({result.stdout.strip()}): it needs display libraries; "
        "reinstall opencv-python-headless after mediapipe (see the Makefile's install recipe)"
    )


def test_lossless_file_gives_every_frame_in_order_then_ends(face_video):
    config = CameraConfig(realtime=False, loop=False)
    with Camera(face_video.path, config) as camera:
        frames = []
        while (frame := camera.read(timeout=10)) is not None:
            frames.append(frame)
        assert camera.status is CameraStatus.ENDED
    assert [f.position for f in frames] == list(range(len(face_video.transforms)))
    assert [f.index for f in frames] == list(range(len(face_video.transforms)))
    assert all(f.image.shape == (480, 640, 3) and f.image.dtype == np.uint8 for f in frames)
    times = [f.captured_at for f in frames]
    assert all(b > a for a, b in zip(times, times[1:]))


def test_file_loops_when_asked(face_video):
    n = len(face_video.transforms)
    config = CameraConfig(realtime=False, loop=True)
    with Camera(face_video.path, config) as camera:
        frames = [camera.read(timeout=10) for _ in range(n + 3)]
        assert camera.status is CameraStatus.RUNNING
    assert [f.position for f in frames] == list(range(n)) + [0, 1, 2]
    assert [f.index for f in frames] == list(range(n + 3))


def test_realtime_file_returns_only_frames_newer_than_the_call(face_video):
    config = CameraConfig(realtime=True, loop=True, fps=200.0)
    with Camera(face_video.path, config) as camera:
        first = camera.read(timeout=10)
        time.sleep(0.05)  # let the reader grab (and drop) a few frames
        second = camera.read(timeout=10)
    assert first is not None and second is not None
    assert second.index > first.index + 1, "frames nobody took were not dropped"


def test_image_folder_is_a_source(tmp_path):
    import cv2

    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i:02d}.png"), np.full((48, 64, 3), 80 * i, np.uint8))
    with Camera(tmp_path, CameraConfig(realtime=False, loop=False)) as camera:
        values = []
        while (frame := camera.read(timeout=10)) is not None:
            values.append(int(frame.image[0, 0, 0]))
    assert values == [0, 80, 160]


def test_missing_file_is_one_clear_error(tmp_path):
    missing = tmp_path / "nope.mp4"
    with pytest.raises(CameraError, match="nope.mp4.*does not exist"):
        Camera(missing)
    with pytest.raises(CameraError, match="camera index -1"):
        Camera(-1)


def test_unreadable_file_is_one_clear_error(tmp_path):
    bad = tmp_path / "noise.avi"
    bad.write_bytes(b"not a video at all" * 100)
    with pytest.raises(CameraError, match="noise.avi"):
        Camera(bad).start()


def test_no_camera_is_a_status_and_keeps_stderr_clean(capfd):
    # No device 97 on any machine this runs on: cv2 prints and returns a
    # closed capture; the camera must say "no-camera" and print nothing.
    camera = Camera(97, CameraConfig(**FAST)).start()
    try:
        wait_for(lambda: camera.status is CameraStatus.NO_CAMERA, what="no-camera")
        assert camera.read(timeout=0.2) is None
        assert "97" in camera.detail
    finally:
        camera.stop()
    out, err = capfd.readouterr()
    assert err == "" and out == ""
    assert camera.status is CameraStatus.CLOSED


class Unpluggable:
    """A real capture of a video file that can be "unplugged": its grab then
    blocks (as a V4L2 read does when the device goes) until released."""

    def __init__(self, capture, switch: "Switch") -> None:
        self._capture, self._switch = capture, switch

    def isOpened(self):  # noqa: N802
        return self._capture.isOpened()

    def grab(self):
        if self._switch.unplugged.is_set():
            self._switch.released.wait(30)
            return False
        return self._capture.grab()

    def retrieve(self):
        return self._capture.retrieve()

    def get(self, prop):
        return self._capture.get(prop)

    def set(self, prop, value):
        return self._capture.set(prop, value)

    def release(self):
        self._capture.release()


class Switch:
    def __init__(self) -> None:
        self.unplugged = threading.Event()
        self.released = threading.Event()
        self.opens = 0
        self.refuse = 0  # the next this-many opens fail, as for an absent device

    def opener(self, source, config):
        self.opens += 1
        if self.unplugged.is_set() or (self.opens > 1 and self.refuse > 0):  # open 1: start()'s probe
            self.refuse = max(self.refuse - 1, 0)

            class Closed:
                def isOpened(self):  # noqa: N802
                    return False

                def release(self):
                    pass

            return Closed()
        return Unpluggable(open_capture(source, config), self)


def test_unplugged_camera_is_reported_and_recovers(face_video):
    switch = Switch()
    config = CameraConfig(realtime=True, loop=True, fps=100.0, **{**FAST, "watchdog_s": 1.0})
    seen = []
    camera = Camera(face_video.path, config, opener=switch.opener, on_status=lambda status, detail: seen.append(status))
    camera.start()
    try:
        before = camera.read(timeout=10)
        assert before is not None and camera.status is CameraStatus.RUNNING
        switch.unplugged.set()  # frames stop; grab hangs
        wait_for(lambda: CameraStatus.NO_CAMERA in seen, what="no-camera after the unplug")
        assert CameraStatus.RECONNECTING in seen
        assert camera.read(timeout=0.1) is None
        switch.unplugged.clear()  # plugged back in
        after = wait_for(lambda: camera.read(timeout=0.5), what="frames after replugging")
        assert after.index > before.index
        assert camera.status is CameraStatus.RUNNING
        assert camera.reopens >= 1 and switch.opens >= 3
    finally:
        switch.released.set()
        camera.stop()
    # In order (a loaded machine may add a spurious stall, so a subsequence):
    # running, then the watchdog's reconnecting, then no camera while it is
    # unplugged, then running again, and closed.
    expected = iter([CameraStatus.RUNNING, CameraStatus.RECONNECTING, CameraStatus.NO_CAMERA, CameraStatus.RUNNING, CameraStatus.CLOSED])
    want = next(expected)
    for status in seen:
        if status is want:
            want = next(expected, None)
    assert want is None, f"statuses seen: {[s.value for s in seen]}"


def test_camera_absent_at_start_is_found_when_it_appears(face_video):
    switch = Switch()
    switch.refuse = 2
    camera = Camera(face_video.path, CameraConfig(realtime=True, fps=100.0, **FAST), opener=switch.opener).start()
    try:
        frame = wait_for(lambda: camera.read(timeout=0.5), what="a frame once the camera appears")
        assert frame is not None and camera.status is CameraStatus.RUNNING
        assert switch.opens >= 3
    finally:
        camera.stop()


def test_a_backend_that_raises_is_no_camera_and_is_retried(face_video):
    calls, healthy = [], threading.Event()

    def opener(source, config):
        calls.append(source)
        if len(calls) > 1 and not healthy.is_set():  # call 1 is start()'s probe
            raise RuntimeError("backend exploded")
        return open_capture(source, config)

    camera = Camera(face_video.path, CameraConfig(realtime=True, fps=100.0, **FAST), opener=opener).start()
    try:
        wait_for(lambda: camera.status is CameraStatus.NO_CAMERA and len(calls) >= 3, what="no-camera after raising opens")
        healthy.set()
        frame = wait_for(lambda: camera.read(timeout=0.5), what="a frame after the backend recovers")
        assert frame is not None and camera.status is CameraStatus.RUNNING
    finally:
        camera.stop()


def test_a_broken_cv2_import_says_how_to_fix_it(tmp_path):
    # A cv2 that fails to import as the GUI build does without libGL.
    (tmp_path / "cv2").mkdir()
    (tmp_path / "cv2" / "__init__.py").write_text("raise ImportError('libGL.so.1: cannot open shared object file')\n")
    code = "from facevalue.engine.sensor.camera import load_cv2\ntry:\n    load_cv2()\nexcept ImportError as e:\n    print(e)\n"
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT)
    from importlib import metadata

    pinned = f"opencv-python-headless=={metadata.version('opencv-python-headless')}"  # the Makefile's repair
    assert "libGL.so.1" in result.stdout and f"pip install --force-reinstall --no-deps {pinned}" in result.stdout


def test_an_image_folder_of_which_nothing_decodes_is_refused_when_probed(tmp_path):
    import cv2

    from facevalue.engine.sensor.camera import check_source

    for name in ("a.png", "b.jpg"):
        (tmp_path / name).write_bytes(b"not an image")
    with pytest.raises(CameraError, match=r"OpenCV decodes none of its 2 images"):
        check_source(tmp_path, probe=True)
    cv2.imwrite(str(tmp_path / "c.png"), np.zeros((4, 4, 3), np.uint8))
    assert check_source(tmp_path, probe=True) == tmp_path  # one that decodes is enough
