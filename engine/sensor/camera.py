"""The camera: frames from a webcam, a video file or an image folder, read in
a worker thread that keeps only the newest one.

Faults are states, not exceptions: a camera that cannot be opened (absent or
busy), stops delivering frames (unplugged: a watchdog on frame times sees
it), or a video file that ends, each show up in ``Camera.status`` while the
supervisor thread reopens the source with back-off. Only a bad file path is
raised, at ``start()``, because that is a caller's mistake, not a fault.

Frames are grabbed continuously (so the driver's buffer never serves stale
ones) but decoded only when a reader asks for one: ``read()`` marks that a
frame is wanted, and the next grabbed frame is decoded and handed over.
"""

from __future__ import annotations

import contextlib
import enum
import logging
import os
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


class CameraStatus(str, enum.Enum):
    OPENING = "opening"
    RUNNING = "running"
    NO_CAMERA = "no-camera"  # could not open: absent, busy, or no permission
    RECONNECTING = "reconnecting"  # frames stopped: reopening with back-off
    ENDED = "ended"  # a file source reached its end with loop=False
    CLOSED = "closed"


class CameraError(ValueError):
    """A source that can never work (a missing or unreadable file)."""


@dataclass(frozen=True)
class CameraConfig:
    """How a source is read. Sizes and rate are requests: a webcam may differ."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    #: Files and folders: play at ``fps`` dropping frames nobody took (True),
    #: or hand over every frame in order, as fast as they are read (False).
    realtime: bool = True
    #: Files and folders: start again at the end (True) or end (False).
    loop: bool = True
    #: No frame for this long means the camera is gone.
    watchdog_s: float = 2.0
    #: Reopen delays: the first, doubled after each failure up to the last.
    backoff_s: float = 0.25
    backoff_max_s: float = 4.0


@dataclass(frozen=True)
class Frame:
    image: np.ndarray  # H×W×3 uint8, BGR as OpenCV gives it
    captured_at: float  # time.monotonic() just after the grab
    index: int  # frames grabbed since start(), over reopenings and loops
    position: int  # frame number within a file or folder (index for a webcam)
    #: Seconds on the source's own clock: ``captured_at`` for a webcam,
    #: ``index / fps`` for a file, however fast it is read. MediaPipe's
    #: smoothing reads its timestamps as real time: a file read fast with
    #: wall-clock stamps looks like a face moving very fast, and lags.
    media_time: float = 0.0


@contextlib.contextmanager
def quiet_stderr():
    """Send file descriptor 2 to a temporary file for the duration, then log
    what was written at debug level.

    OpenCV's backends and MediaPipe's C++ code print to the process' stderr
    (``cv2.VideoCapture(0)`` with no camera prints, it does not raise), which
    would scribble over a terminal UI. This is process-wide: keep it short.
    """
    with _STDERR_LOCK:
        try:
            saved = os.dup(2)
        except OSError:  # no fd 2 at all: nothing to protect
            yield
            return
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                sink.seek(0)
                noise = sink.read().decode(errors="replace").strip()
                if noise:
                    log.debug("native stderr: %s", noise)


_STDERR_LOCK = threading.RLock()


def load_cv2():
    """``cv2``, or an ImportError that says how to fix its usual cause."""
    try:
        import cv2
    except ImportError as error:
        from importlib import metadata

        try:  # the version installed: another one's files would mix with the GUI build's in cv2/
            pin = f"=={metadata.version('opencv-python-headless')}"
        except metadata.PackageNotFoundError:
            pin = ""
        raise ImportError(
            f"OpenCV does not import ({error}): mediapipe's opencv-contrib-python (a GUI build) probably "
            f"replaced the headless one; run: pip install --force-reinstall --no-deps opencv-python-headless{pin}"
        ) from None
    return cv2


def _silence_opencv(cv2) -> None:
    # OpenCV's own logger is quiet once told; backends (FFmpeg, GStreamer)
    # are caught by quiet_stderr around open().
    with contextlib.suppress(AttributeError):
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)


class _ImageFiles:
    """The small part of ``cv2.VideoCapture``'s interface the reader uses,
    over a list of image files (an image folder, or one image)."""

    def __init__(self, files: list[Path]) -> None:
        import cv2

        self._cv2, self._files, self._next, self._image = cv2, files, 0, None

    def isOpened(self) -> bool:  # noqa: N802 - cv2's names
        return bool(self._files)

    def grab(self) -> bool:
        if self._next >= len(self._files):
            return False
        self._current, self._next = self._files[self._next], self._next + 1
        return True

    def retrieve(self):
        image = self._cv2.imread(str(self._current), self._cv2.IMREAD_COLOR)
        return image is not None, image

    def get(self, prop: int) -> float:
        if prop == self._cv2.CAP_PROP_POS_FRAMES:
            return float(self._next)
        return 0.0

    def set(self, prop: int, value: float) -> bool:
        if prop == self._cv2.CAP_PROP_POS_FRAMES:
            self._next = int(value)
            return True
        return False

    def release(self) -> None:
        self._files = []


def open_capture(source: int | str | Path, config: CameraConfig):
    """Opens ``source`` with OpenCV; returns a capture, opened or not. Keeps
    OpenCV's complaints off the terminal."""
    cv2 = load_cv2()

    _silence_opencv(cv2)
    if isinstance(source, int):
        with quiet_stderr():
            capture = cv2.VideoCapture(source)
            if capture.isOpened():
                capture.set(cv2.CAP_PROP_FRAME_WIDTH, config.width)
                capture.set(cv2.CAP_PROP_FRAME_HEIGHT, config.height)
                capture.set(cv2.CAP_PROP_FPS, config.fps)
                # One buffered frame at most where the backend allows it.
                capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        return capture
    path = Path(source)
    if path.is_dir():
        return _ImageFiles(sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES))
    if path.suffix.lower() in IMAGE_SUFFIXES:
        return _ImageFiles([path])
    with quiet_stderr():
        return cv2.VideoCapture(str(path))


def check_source(source: int | str | Path, probe: bool = False) -> int | Path:
    """A device index, or an existing file or folder; else ``CameraError``.
    ``probe``: also open a file once, so one OpenCV cannot read is refused."""
    if isinstance(source, (int, np.integer)) and not isinstance(source, bool):
        if source < 0:
            raise CameraError(f"camera index {source} is negative: expected 0, 1, ... or a video file")
        return int(source)
    if isinstance(source, str) and source.strip().isdigit():
        return int(source)
    path = Path(source).expanduser()
    if not path.exists():
        raise CameraError(f"camera source {str(source)!r} does not exist: expected a device index, a video file or an image folder")
    if path.is_dir() and not any(p.suffix.lower() in IMAGE_SUFFIXES for p in path.iterdir()):
        raise CameraError(f"image folder {str(path)!r} has no images ({', '.join(IMAGE_SUFFIXES)})")
    if probe and path.is_file():
        probe_file(path)
    if probe and path.is_dir():
        _probe_folder(path)
    return path


def _probe_folder(path: Path) -> None:
    """An image folder of which OpenCV decodes nothing would show "no face"
    for ever: refuse it now. Stops at the first image that decodes."""
    cv2 = load_cv2()
    images = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not any(cv2.imread(str(p), cv2.IMREAD_COLOR) is not None for p in images):
        raise CameraError(f"image folder {str(path)!r}: OpenCV decodes none of its {len(images)} image"
                          f"{'s' if len(images) != 1 else ''}; expected image files it can read")


def probe_file(path, opener=open_capture, config: CameraConfig | None = None,
               expected: str = "a video file, an image or an image folder") -> None:
    """Opens a file once: a file OpenCV cannot open never will, so say so
    now, in one line (``CameraError``); ``expected``: what the caller takes."""
    capture = opener(path, config or CameraConfig())
    opened = capture.isOpened()
    capture.release()
    if not opened:
        raise CameraError(f"cannot read video {str(path)!r}: OpenCV could not open it (expected {expected})")


class Camera:
    """A camera, video file or image folder read by a background thread.

    ``start()`` begins; ``read(timeout)`` returns the newest frame captured
    after the call (or ``None`` on timeout, end or close: see ``status``);
    ``stop()`` ends the threads and releases the device. ``status`` and
    ``detail`` say what the source is doing, for the UI to show.
    ``opener(source, config)`` is how captures are made (tests replace it);
    ``on_status(status, detail)``, if given, is called on every change of
    status, from the camera's threads.
    """

    def __init__(self, source: int | str | Path, config: CameraConfig | None = None, opener=open_capture, on_status=None) -> None:
        self.source = check_source(source)
        self._on_status = on_status
        self.config = config or CameraConfig()
        self.is_file = not isinstance(self.source, int)
        self._opener = opener
        self._cond = threading.Condition()
        self._frame: Frame | None = None
        self._wanted = False
        self._index = 0
        self._status = CameraStatus.CLOSED
        self._detail = ""
        self._stop = threading.Event()
        self._generation = 0
        self._last_grab = 0.0
        self._supervisor: threading.Thread | None = None
        self._readers: list[threading.Thread] = []
        self.reopens = 0
        self.reader_cpu_s = 0.0  # CPU seconds the reader threads used (for the bench)

    # --- the caller's side -----------------------------------------------

    @property
    def status(self) -> CameraStatus:
        return self._status

    @property
    def detail(self) -> str:
        return self._detail

    def start(self) -> "Camera":
        if self.is_file:
            probe_file(self.source, self._opener, self.config)
        self._stop.clear()
        self._set_status(CameraStatus.OPENING, f"opening {self._name()}")
        self._supervisor = threading.Thread(target=self._supervise, name="camera-supervisor", daemon=True)
        self._supervisor.start()
        return self

    def read(self, timeout: float | None = 1.0, after: int = -1) -> Frame | None:
        """The next frame with ``index > after`` (by default any frame grabbed
        after this call), waiting up to ``timeout`` seconds."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            if after < 0:
                after = self._frame.index if self._frame is not None else -1
            self._wanted = True
            self._cond.notify_all()
            while self._frame is None or self._frame.index <= after:
                if self._stop.is_set() or self._status in (CameraStatus.ENDED, CameraStatus.CLOSED):
                    return None
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None
                self._cond.wait(remaining if remaining is None else min(remaining, 0.25))
            return self._frame

    def stop(self) -> None:
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        if self._supervisor is not None:
            self._supervisor.join(timeout=5)
        for reader in self._readers:
            reader.join(timeout=1)  # one stuck in a dead device's grab is left behind (a daemon)
        self._set_status(CameraStatus.CLOSED, "closed")

    def __enter__(self) -> "Camera":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- the threads -------------------------------------------------------

    def _name(self) -> str:
        return f"camera {self.source}" if not self.is_file else repr(str(self.source))

    def _set_status(self, status: CameraStatus, detail: str) -> None:
        with self._cond:
            changed = status != self._status
            self._status, self._detail = status, detail
            self._cond.notify_all()
        if changed:
            log.info("%s: %s (%s)", self._name(), status.value, detail)
            if self._on_status is not None:
                self._on_status(status, detail)

    def _supervise(self) -> None:
        """Opens the source, starts a reader, and watches it: a reader that
        fails or goes quiet for ``watchdog_s`` is abandoned and the source
        reopened after a back-off that doubles with each failure."""
        c = self.config
        delay = c.backoff_s
        while not self._stop.is_set():
            try:
                capture = self._opener(self.source, c)
                opened = capture.isOpened()
            except Exception as error:  # a backend that throws is a camera that cannot open
                log.info("%s: opening raised %r", self._name(), error)  # info: warnings reach stderr by default
                capture, opened = None, False
            if not opened:
                if capture is not None:
                    capture.release()
                self._set_status(CameraStatus.NO_CAMERA, f"{self._name()} could not be opened (absent, busy or not permitted); retrying in {delay:g} s")
                if self._stop.wait(delay):
                    break
                delay = min(delay * 2, c.backoff_max_s)
                continue
            with self._cond:
                self._generation += 1
                generation = self._generation
                self._last_grab = time.monotonic()
            outcome: list[str] = []
            reader = threading.Thread(target=self._read_loop, args=(capture, generation, outcome), name="camera-reader", daemon=True)
            self._readers = [r for r in self._readers if r.is_alive()] + [reader]
            reader.start()
            # Watch the reader. Files may idle while nobody wants a frame
            # (realtime=False), so only webcams and realtime files are watched.
            watched = not self.is_file or c.realtime
            while not self._stop.is_set() and reader.is_alive():
                reader.join(timeout=min(0.1, c.watchdog_s / 4))
                if watched and time.monotonic() - self._last_grab > c.watchdog_s:
                    outcome.append("stalled")
                    break
            with self._cond:
                self._generation += 1  # a stuck reader exits when its grab returns
            if self._stop.is_set():
                break
            if outcome and outcome[-1] == "ended":
                self._set_status(CameraStatus.ENDED, f"{self._name()} ended")
                break
            if "running" in outcome:
                delay = c.backoff_s  # it had worked: start the back-off afresh
            why = f"no frame for {c.watchdog_s:g} s" if outcome and outcome[-1] == "stalled" else "frames stopped"
            self.reopens += 1
            self._set_status(CameraStatus.RECONNECTING, f"{self._name()}: {why}; reopening in {delay:g} s")
            if self._stop.wait(delay):
                break
            delay = min(delay * 2, c.backoff_max_s)

    def _read_loop(self, capture, generation: int, outcome: list[str]) -> None:
        import cv2

        c = self.config
        period = 1.0 / c.fps if c.fps > 0 else 0.0
        file_fps = (capture.get(cv2.CAP_PROP_FPS) or c.fps) if self.is_file else 0.0
        paced = self.is_file and c.realtime
        next_due = time.monotonic()
        cpu_start, cpu_base = time.thread_time(), self.reader_cpu_s
        got_any = False
        try:
            while not self._stop.is_set() and generation == self._generation:
                if self.is_file and not c.realtime:
                    with self._cond:  # lossless: read a frame only when one is wanted
                        while not self._wanted and not self._stop.is_set() and generation == self._generation:
                            self._cond.wait(0.25)
                    if self._stop.is_set() or generation != self._generation:
                        break
                if paced:
                    wait = next_due - time.monotonic()
                    if wait > 0 and self._stop.wait(wait):
                        break
                    next_due = max(next_due + period, time.monotonic() - period)
                position = int(capture.get(cv2.CAP_PROP_POS_FRAMES)) if self.is_file else self._index
                if not capture.grab():
                    if self.is_file and got_any and c.loop:
                        capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
                        if capture.grab():
                            position = 0
                        else:
                            outcome.append("failed")
                            return
                    elif self.is_file and got_any:
                        outcome.append("ended")
                        return
                    else:
                        outcome.append("failed")
                        return
                now = time.monotonic()
                got_any = True
                self.reader_cpu_s = cpu_base + time.thread_time() - cpu_start
                with self._cond:
                    if generation != self._generation:
                        break
                    self._last_grab = now
                    index = self._index
                    self._index += 1
                    wanted = self._wanted
                if self._status != CameraStatus.RUNNING:
                    outcome.append("running")
                    self._set_status(CameraStatus.RUNNING, f"{self._name()} delivering frames")
                if not wanted:
                    continue  # nobody is waiting: skip decoding this one
                ok, image = capture.retrieve()
                if not ok or image is None:
                    continue
                with self._cond:
                    media_time = index / file_fps if self.is_file and file_fps > 0 else now
                    self._frame = Frame(image, now, index, position, media_time)
                    self._wanted = False
                    self._cond.notify_all()
        except Exception as error:  # a backend error mid-stream: reopen, as for an unplug
            log.info("%s: reading raised %r", self._name(), error)
            outcome.append("failed")
        finally:
            capture.release()
