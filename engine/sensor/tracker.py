"""Face landmarks: MediaPipe's FaceLandmarker, mapped to the iBUG 68 points.

``Landmarker`` turns one image into 68 pixel points (or ``None``: no face is
a normal result). ``FaceTracker`` joins it to a ``Camera`` for the app.

Both take ``modalities`` (``modalities.MODALITIES``' names): beside the 68
points, each frame then gives each modality's vector from its reader. Only
the bundles those modalities need are loaded (``modalities.models_for``);
one face landmarker serves them all, on the attention bundle when one needs
real irises (gaze), since its 468 mesh points are the plain one's too.
"""

from __future__ import annotations

import dataclasses
import importlib
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .camera import Camera, CameraConfig, CameraStatus, quiet_stderr
from .status import FaceStatus
from ..landmarks import N_LANDMARKS

#: MediaPipe face-mesh index for each iBUG/dlib point, in iBUG order: jaw
#: 0-16, brows 17-26, nose 27-35, eyes 36-47, outer lips 48-59, inner lips
#: 60-67. Source: a table chosen among public tables (which
#: disagree on about 22 points: jaw, brow ends, nose bridge, inner lip) by
#: comparison with dlib's 68-point predictor on a real photo. It uses only
#: points 0-467, so the iris placeholders of the offline build never matter.
IBUG_FROM_MESH: tuple[int, ...] = (
    127, 234, 93, 58, 172, 136, 149, 148, 152, 377, 378, 365, 397, 288, 323, 454, 356,  # jaw
    70, 63, 105, 66, 107,  # brow, image left
    336, 296, 334, 293, 300,  # brow, image right
    168, 197, 5, 4,  # nose bridge
    75, 97, 2, 326, 305,  # lower nose
    33, 160, 158, 133, 153, 144,  # eye, image left
    362, 385, 387, 263, 373, 380,  # eye, image right
    61, 39, 37, 0, 267, 269, 291, 321, 314, 17, 84, 91,  # outer lips
    78, 82, 13, 312, 308, 317, 14, 87,  # inner lips
)
assert len(IBUG_FROM_MESH) == N_LANDMARKS and max(IBUG_FROM_MESH) < 468
_IBUG_INDEX = np.array(IBUG_FROM_MESH, dtype=np.intp)


#: How often the camera worker runs the body's readers (the ``held``
#: modalities: pose and hands), in seconds of the source's time: each runs
#: on a frame once this long has passed since it last ran, and its last
#: reading is held on the frames between. At a webcam's 30 fps that is one
#: frame in three, pose and hands on different frames (``held_to_run``);
#: frames more than 0.15 s apart (the pilots' simulated webcam steps 0.3 s)
#: run both on every frame. The body moves slowly, and each of
#: these readers costs 10-25 ms a frame where the face and its other readers
#: cost 4-6 in all (docs/results/body-language.md). ``TrackerConfig(
#: body_period_s=0)`` runs them on every frame.
BODY_PERIOD_S = 0.1


@dataclass(frozen=True)
class TrackerConfig:
    """FaceLandmarker settings (MediaPipe's defaults), the bundle to use and
    how often the body's readers run (``BODY_PERIOD_S``)."""

    min_detection_confidence: float = 0.5
    min_presence_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    #: A ``.task`` bundle; ``None`` means the installed one (installed on
    #: first use if there is none).
    model_path: str | None = None
    #: Seconds of the source's time between two runs of each body reader
    #: (``BODY_PERIOD_S``); 0: every frame.
    body_period_s: float = BODY_PERIOD_S


@dataclass(frozen=True)
class FaceFrame:
    """One result. ``points`` is (68, 2) float pixel coordinates (x right, y
    down) in iBUG order, or ``None`` when ``present`` is False. Times are
    ``time.monotonic()`` seconds: when the frame was grabbed and when its
    landmarks were ready. ``index`` is the camera's frame counter (-1 when
    there was no frame); ``detail`` is a line for the UI."""

    points: np.ndarray | None
    captured_at: float
    detected_at: float
    present: bool
    status: FaceStatus
    index: int = -1
    detail: str = ""
    #: Each asked-for modality's vector beyond ``face`` (which is ``points``),
    #: by name; all NaN when the frame had none of it or there was no frame.
    modalities: dict[str, np.ndarray] = field(default_factory=dict)


def mesh_to_ibug(mesh: np.ndarray) -> np.ndarray:
    """(478 or 468, k) mesh points -> (68, k) iBUG points."""
    return mesh[_IBUG_INDEX]


class _MeshReader:
    """MediaPipe's ``detect_for_video`` with its result read as one numpy
    array: (n, 3) normalised x, y, z of the first face, or ``None``.

    The public call builds one Python ``NormalizedLandmark`` per point (478
    a frame) from the C result before anything reads them; that cost 0.9 ms
    a frame of the camera worker's 5-8 (measured beside the public call,
    docs/results/body-language.md). This makes the same C call through the
    task's own dispatcher (``_lib``, ``_handle``: mediapipe 1.x's ctypes
    binding) and copies x, y, z out of the C array in one read; the numbers
    are the same floats. A mediapipe without that binding, or whose
    landmark struct does not start with the three floats, gets the public
    call (``fast`` False)."""

    def __init__(self, landmarker) -> None:
        self._landmarker = landmarker
        self.fast = False
        try:
            import ctypes

            from mediapipe.tasks.python.components.containers import landmark_c
            from mediapipe.tasks.python.vision import face_landmarker

            fields = [(f[0], f[1]) for f in landmark_c.MpNormalizedLandmarkC._fields_[:3]]
            point = landmark_c.MpNormalizedLandmarkC
            if fields != [("x", ctypes.c_float), ("y", ctypes.c_float), ("z", ctypes.c_float)] or (
                    point.x.offset, point.y.offset, point.z.offset) != (0, 4, 8):  # fmt: skip
                return
            call = landmarker._lib.MpFaceLandmarkerDetectForVideo
            close = landmarker._lib.MpFaceLandmarkerCloseResult
            handle = landmarker._handle
        except (ImportError, AttributeError, TypeError):
            return
        self._ctypes, self._result_type = ctypes, face_landmarker.MpFaceLandmarkerResultC
        self._call, self._close, self._handle = call, close, handle
        self._dtype = np.dtype({"names": ["x", "y", "z"], "formats": ["<f4"] * 3, "offsets": [0, 4, 8],
                                "itemsize": ctypes.sizeof(point)})  # fmt: skip
        self.fast = True

    def __call__(self, frame, ms: int) -> np.ndarray | None:
        if not self.fast:
            result = self._landmarker.detect_for_video(frame, ms)
            if not result.face_landmarks:
                return None
            return np.array([(p.x, p.y, p.z) for p in result.face_landmarks[0]], dtype=np.float64)
        ctypes = self._ctypes
        result = self._result_type()
        self._call(self._handle, frame._image_ptr, None, ms, ctypes.byref(result))
        try:
            if result.face_landmarks_count == 0:
                return None
            face = result.face_landmarks[0]
            n = face.landmarks_count
            if n == 0:
                return None
            raw = (ctypes.c_char * (n * self._dtype.itemsize)).from_address(ctypes.addressof(face.landmarks.contents))
            points = np.frombuffer(raw, dtype=self._dtype, count=n)
            out = np.empty((n, 3), dtype=np.float64)
            out[:, 0], out[:, 1], out[:, 2] = points["x"], points["y"], points["z"]  # copied before the result is freed
            return out
        finally:
            self._close(ctypes.byref(result))


def resolve_model(model_path: str | None = None, progress: bool = False, modalities=("face",)) -> str:
    """The face landmarker's bundle: the given one (checked) or the installed
    one (the attention bundle when ``modalities`` need it). Every other
    bundle ``modalities`` need is installed too, so their readers find it."""
    from . import models

    needed = bundles_for(modalities)
    for name in needed[1:]:
        models.ensure_bundle(progress=progress, bundle=name)
    if model_path is not None:
        models.check_bundle(Path(model_path))
        return str(model_path)
    return models.ensure_bundle(progress=progress, bundle=needed[0]).path


def check_modalities(modalities) -> tuple[str, ...]:
    """``modalities`` (names, or ``"face,gaze"``) in the registry's order,
    ``face`` always among them: the 68 points come with every frame."""
    from .modalities import MODALITIES, parse_modalities

    if isinstance(modalities, str):
        names = parse_modalities(modalities)
    else:
        names = tuple(modalities)
        for name in names:
            if name not in MODALITIES:
                raise ValueError(f"unknown modality {name!r}: expected some of {', '.join(MODALITIES)}")
    return tuple(n for n in MODALITIES if n in names or n == "face")


def bundles_for(modalities) -> tuple[str, ...]:
    """The bundles a worker loads for ``modalities``, the face landmarker's
    first: ``attention`` stands in for ``face`` when both are named."""
    from .modalities import models_for

    needed = models_for(check_modalities(modalities))
    face = "attention" if "attention" in needed else "face"
    return (face,) + tuple(n for n in needed if n not in ("face", "attention"))


def make_reader(name: str):
    """The reader of modality ``name``, imported from its registry path."""
    from .modalities import MODALITIES

    path = MODALITIES[name].reader
    module, _, attribute = path.partition(":")
    package = __package__.rsplit(".", 2)[0]  # the registry's paths start at the package: engine.sensor...
    try:
        factory = getattr(importlib.import_module(f"{package}.{module}"), attribute)
    except (ImportError, AttributeError) as error:
        raise ImportError(f"modality {name!r} needs its reader {path}, which cannot be imported ({error})") from None
    return factory()


class _Held:
    """A ``held`` modality's reading in the camera worker (``BODY_PERIOD_S``):
    its reader runs on some frames (``held_to_run`` says which) and its last
    reading is given again on the others. ``runs`` counts its runs."""

    def __init__(self, period: float) -> None:
        self.period = float(period)
        self.runs = 0
        self.reset()

    def reset(self) -> None:
        self._value: np.ndarray | None = None
        self._last = 0.0
        self._face = False

    def lateness(self, face: bool, t: float) -> float | None:
        """How long past due the reader is at time ``t`` (seconds; a tenth of
        a period early counts as due, for a camera's jitter), ``inf`` when
        nothing held fits this frame (nothing read yet or since ``reset()``,
        the source's time gone back, or a face where the reading had none or
        the reverse: a reading made with a face is never held onto a frame
        without one), ``None`` when it is not due."""
        if self._value is None or face != self._face or t < self._last:
            return float("inf")
        late = t - self._last - self.period
        return late if late >= -0.1 * self.period else None

    def run(self, read, image, mesh, t: float) -> np.ndarray:
        self._value = read(image, mesh)
        self._last, self._face = t, mesh is not None
        self.runs += 1
        return self._value.copy()

    def held(self) -> np.ndarray:
        return self._value.copy()


def held_to_run(held: dict[str, "_Held"], face: bool, t: float) -> list[str]:
    """Which held readers run on a frame at time ``t``: each that is due by
    half a period or more, or has nothing it may hold (``_Held.lateness``);
    else, of those just due, the one most past due (the first named on a
    tie), the others a frame later. So at 30 fps, pose and hands run on
    different frames, each once in three; frames more than 0.15 s apart
    run every one."""
    late = {name: h.lateness(face, t) for name, h in held.items()}
    due = {name: v for name, v in late.items() if v is not None}
    now = [name for name, v in due.items() if v >= 0.5 * held[name].period]
    if not now and due:
        now = [max(due, key=lambda name: due[name])]  # max keeps the first of equals
    return now


class Landmarker:
    """FaceLandmarker in VIDEO mode on one face.

    Give frames in time order: ``detect`` turns ``captured_at`` (seconds) into
    strictly increasing millisecond timestamps as VIDEO mode requires. Use
    one instance from one thread, and ``close()`` it (or use ``with``):
    MediaPipe's own finaliser prints an exception when left to run at exit.
    """

    def __init__(self, config: TrackerConfig | None = None, progress: bool = False, modalities=("face",)) -> None:
        from mediapipe.tasks.python import BaseOptions, vision

        from .camera import load_cv2

        self._cv2 = load_cv2()
        self.config = c = config or TrackerConfig()
        self.modalities = check_modalities(modalities)
        #: The bundles this worker loads, the face landmarker's first.
        self.bundles = bundles_for(self.modalities)
        self.model_path = resolve_model(c.model_path, progress=progress, modalities=self.modalities)
        self._landmarker = None
        self.readers: dict = {}
        options = vision.FaceLandmarkerOptions(
            base_options=BaseOptions(model_asset_path=self.model_path),
            running_mode=vision.RunningMode.VIDEO,
            num_faces=1,
            min_face_detection_confidence=c.min_detection_confidence,
            min_face_presence_confidence=c.min_presence_confidence,
            min_tracking_confidence=c.min_tracking_confidence,
        )
        # Creation prints TFLite and glog lines to fd 2; keep them off the terminal.
        try:
            with quiet_stderr():
                self._landmarker = vision.FaceLandmarker.create_from_options(options)
        except (RuntimeError, ValueError) as error:
            from .models import ModelError

            reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise ModelError(f"MediaPipe cannot load {self.model_path!r}: {reason}") from None
        self._read_mesh = _MeshReader(self._landmarker)
        self._t0: float | None = None
        self._last_ms = -1
        #: The last frame's ``captured_at`` (``None`` before the first).
        self.last_time: float | None = None
        #: The ``held`` modalities' schedules (``BODY_PERIOD_S``), by name.
        self.held: dict[str, _Held] = {}
        try:
            from .modalities import MODALITIES

            for name in self.modalities:
                if name != "face":
                    self.readers[name] = make_reader(name)
                    if MODALITIES[name].held and c.body_period_s > 0:
                        self.held[name] = _Held(c.body_period_s)
        except BaseException:
            self.close()
            raise

    def timestamp_ms(self, captured_at: float) -> int:
        """Milliseconds since the first frame, forced strictly increasing."""
        if self._t0 is None:
            self._t0 = captured_at
        self.last_time = captured_at
        ms = max(int(round((captured_at - self._t0) * 1000.0)), self._last_ms + 1)
        self._last_ms = ms
        return ms

    def detect(self, image: np.ndarray, captured_at: float | None = None, bgr: bool = True) -> np.ndarray | None:
        """(68, 2) pixel points of the face in ``image`` (H×W×3 uint8), or
        ``None`` when there is none. ``captured_at`` is the frame's time in
        seconds on the source's clock (``Frame.media_time``): MediaPipe
        smooths points over time, so it must advance as the video does."""
        mesh = self._detect(image, captured_at, bgr)
        if mesh is None:
            return None
        h, w = image.shape[:2]
        return mesh[_IBUG_INDEX, :2] * (w, h)

    def detect_mesh(self, image: np.ndarray, captured_at: float | None = None, bgr: bool = True) -> np.ndarray | None:
        """``detect``'s frame as the whole mesh: (478, 3) pixels (x, y, and
        z in x's pixel scale, + away from the camera), or ``None``. The 68
        points are ``mesh_to_ibug(mesh)[:, :2]``."""
        mesh = self._detect(image, captured_at, bgr)
        if mesh is None:
            return None
        h, w = image.shape[:2]
        return mesh * (w, h, w)

    def sense(self, image: np.ndarray, captured_at: float | None = None, bgr: bool = True):
        """``(points, vectors)``: ``detect``'s 68 points (or ``None``) and each
        modality's vector beyond ``face`` by name, its reader given the BGR
        frame and the mesh (``detect_mesh``'s, or ``None``). The ``held``
        modalities' readers (pose, hands) run on some frames only, their last
        reading given again between (``BODY_PERIOD_S``)."""
        if not self.readers:
            return self.detect(image, captured_at, bgr), {}
        mesh = self.detect_mesh(image, captured_at, bgr)
        points = None if mesh is None else mesh_to_ibug(mesh)[:, :2]
        frame = image if bgr else self._cv2.cvtColor(image, self._cv2.COLOR_RGB2BGR)
        t = self.last_time
        run = set(held_to_run(self.held, mesh is not None, t)) if self.held else set()
        vectors = {}
        for name, read in self.readers.items():
            held = self.held.get(name)
            if held is None:
                vectors[name] = read(frame, mesh)
            else:
                vectors[name] = held.run(read, frame, mesh, t) if name in run else held.held()
        return points, vectors

    def reset(self) -> None:
        """A session starts: readers that keep state between frames forget it,
        and the held modalities read again on the next frame."""
        for read in self.readers.values():
            if hasattr(read, "reset"):
                read.reset()
        for held in self.held.values():
            held.reset()

    def _detect(self, image: np.ndarray, captured_at: float | None, bgr: bool) -> np.ndarray | None:
        """The first face's mesh in normalised coordinates ((478, 3) floats), or ``None``."""
        import mediapipe as mp

        if self._landmarker is None:
            raise RuntimeError("Landmarker is closed")
        image = np.asarray(image)
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise ValueError(f"image has shape {image.shape} and dtype {image.dtype}: expected H×W×3 uint8")
        # cvtColor: a strided numpy flip costs 30 times as much (1.1 ms a frame).
        rgb = self._cv2.cvtColor(image, self._cv2.COLOR_BGR2RGB) if bgr else np.ascontiguousarray(image)
        frame = mp.Image(image_format=mp.ImageFormat.SRGB, data=rgb)
        ms = self.timestamp_ms(time.monotonic() if captured_at is None else captured_at)
        return self._read_mesh(frame, ms)  # (n, 3) normalised, or None

    def close(self) -> None:
        readers, self.readers = self.readers, {}
        for read in readers.values():
            if hasattr(read, "close"):
                read.close()
        if self._landmarker is not None:
            with quiet_stderr():
                self._landmarker.close()
            self._landmarker = None

    def __enter__(self) -> "Landmarker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_CAMERA_TO_FACE = {
    CameraStatus.OPENING: FaceStatus.OPENING,
    CameraStatus.NO_CAMERA: FaceStatus.NO_CAMERA,
    CameraStatus.RECONNECTING: FaceStatus.RECONNECTING,
    CameraStatus.ENDED: FaceStatus.ENDED,
    CameraStatus.CLOSED: FaceStatus.ENDED,
    CameraStatus.RUNNING: FaceStatus.NO_FACE,
}


class FaceTracker:
    """The sensor for the app: a camera and a landmarker, read in one thread.

    ::

        tracker = FaceTracker()            # settings: TrackerConfig, CameraConfig
        tracker.open(0)                    # device index, video file or image folder
        while running:                     # in a worker thread
            face = tracker.read()          # -> FaceFrame, within about `timeout` s
            ...                            # face.points is (68, 2) or None; face.status
        tracker.close()

    ``open`` raises ``CameraError`` for a source that can never work (a
    missing file) and ``ModelError`` when no model can be installed; every
    other fault (no camera, unplugged, file ended) is a ``FaceFrame.status``.
    ``read`` never raises for those: without a frame it returns a
    ``FaceFrame`` with ``present=False``, ``index=-1`` and the camera's
    status. The landmarker is made by, and belongs to, the thread that calls
    ``open``: call ``read`` from that thread (the app's worker) only.
    """

    def __init__(self, config: TrackerConfig | None = None, camera_config: CameraConfig | None = None,
                 modalities=("face",)) -> None:  # fmt: skip
        self.config = config or TrackerConfig()
        self.camera_config = camera_config or CameraConfig()
        #: What each frame senses: the 68 points, and ``FaceFrame.modalities``' vectors.
        self.modalities = check_modalities(modalities)
        self.camera: Camera | None = None
        self._landmarker: Landmarker | None = None
        self._owner: int | None = None
        self._lock = threading.Lock()

    def open(self, camera: int | str | Path, progress: bool = False, opener=None) -> "FaceTracker":
        self.close()
        model_path = resolve_model(self.config.model_path, progress=progress, modalities=self.modalities)
        kwargs = {} if opener is None else {"opener": opener}
        camera_ = Camera(camera, self.camera_config, **kwargs)  # a bad path raises before the model loads
        landmarker = Landmarker(dataclasses.replace(self.config, model_path=model_path), modalities=self.modalities)
        try:
            camera_.start()
        except BaseException:
            landmarker.close()
            raise
        with self._lock:
            self._landmarker, self._owner = landmarker, threading.get_ident()
        self.camera = camera_
        return self

    def read(self, timeout: float = 1.0) -> FaceFrame:
        self._own_landmarker()  # raises when called from a thread that does not own it
        camera = self.camera
        if camera is None:
            now = time.monotonic()
            return FaceFrame(None, now, now, False, FaceStatus.ENDED, detail="tracker not open")
        frame = camera.read(timeout=timeout)
        if frame is None:
            now = time.monotonic()
            return FaceFrame(None, now, now, False, _CAMERA_TO_FACE[camera.status], detail=camera.detail,
                             modalities=self._no_vectors())  # fmt: skip
        with self._lock:
            landmarker = self._own_landmarker()
            if landmarker is None:  # closed meanwhile
                now = time.monotonic()
                return FaceFrame(None, frame.captured_at, now, False, FaceStatus.ENDED, frame.index, "tracker closed",
                                 self._no_vectors())  # fmt: skip
            points, vectors = landmarker.sense(frame.image, frame.media_time)
        detected_at = time.monotonic()
        if points is None:
            return FaceFrame(None, frame.captured_at, detected_at, False, FaceStatus.NO_FACE, frame.index, "no face in view", vectors)
        return FaceFrame(points, frame.captured_at, detected_at, True, FaceStatus.TRACKING, frame.index, "tracking", vectors)

    def _no_vectors(self) -> dict[str, np.ndarray]:
        """Each modality's vector for a frame that never came: all NaN."""
        from .modalities import MODALITIES

        return {name: np.full(len(MODALITIES[name].fields), np.nan) for name in self.modalities if name != "face"}

    def reset(self) -> None:
        """A session starts: the readers that keep state between frames
        (motion) forget the last session's. From the reading thread."""
        landmarker = self._own_landmarker()
        if landmarker is not None:
            landmarker.reset()

    def _own_landmarker(self) -> Landmarker | None:
        me = threading.get_ident()
        if self._landmarker is not None and self._owner != me:
            raise RuntimeError(f"FaceTracker.read() called from thread {me}: it belongs to thread {self._owner}, which opened it")
        return self._landmarker

    def close(self) -> None:
        camera, self.camera = self.camera, None
        if camera is not None:
            camera.stop()
        with self._lock:
            if self._landmarker is not None:
                self._landmarker.close()
            self._landmarker, self._owner = None, None

    def __enter__(self) -> "FaceTracker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class FileResult:
    """One frame of ``landmarks_in_file``."""

    frame: int
    points: np.ndarray | None
    detect_ms: float
    image: np.ndarray


def landmarks_in_file(path: str | Path, config: TrackerConfig | None = None, progress: bool = False):
    """Yields a ``FileResult`` for an image, or for every frame of a video
    (read through the camera thread, in order, none dropped)."""
    from .camera import IMAGE_SUFFIXES, CameraConfig, CameraError, probe_file

    expected = "an image or a video file"
    source = Path(path)
    if not source.exists():
        raise CameraError(f"{str(path)!r} does not exist: expected {expected}")
    if not source.is_file():
        raise CameraError(f"{str(path)!r} is not a file: expected {expected}")
    image = None
    if source.suffix.lower() in IMAGE_SUFFIXES:
        image = _read_image(source)  # before the model loads: a file it cannot read is said at once
    else:
        probe_file(source, expected=expected)
    with Landmarker(config, progress=progress) as landmarker:
        if image is not None:
            start = time.perf_counter()
            points = landmarker.detect(image, 0.0)
            yield FileResult(0, points, (time.perf_counter() - start) * 1000, image)
            return
        with Camera(source, CameraConfig(realtime=False, loop=False)) as camera:
            while (frame := camera.read(timeout=30)) is not None:
                start = time.perf_counter()
                points = landmarker.detect(frame.image, frame.media_time)
                yield FileResult(frame.position, points, (time.perf_counter() - start) * 1000, frame.image)


def _read_image(source: Path) -> np.ndarray:
    """The image in ``source``, or a ``CameraError`` that says why not in
    words: read here and decoded from memory, since ``cv2.imread`` of a file
    it may not open prints OpenCV's ``[ WARN:0@…] … findDecoder`` line on
    stderr and says only that nothing was decoded."""
    from .camera import CameraError, load_cv2

    try:
        data = source.read_bytes()
    except OSError as error:
        raise CameraError(f"cannot read image {str(source)!r}: {error.strerror or error}") from None
    if not data:
        raise CameraError(f"cannot read image {str(source)!r}: the file is empty")
    cv2 = load_cv2()
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise CameraError(f"cannot read image {str(source)!r}: OpenCV could not decode it")
    return image


def draw_points(image: np.ndarray, points: np.ndarray | None) -> np.ndarray:
    """A copy of ``image`` with the 68 points drawn (green dots, numbered
    every fifth), for ``facevalue landmarks --draw``."""
    import cv2

    out = image.copy()
    if points is None:
        return out
    radius = max(1, round(min(out.shape[:2]) / 300))
    for i, (x, y) in enumerate(np.round(points).astype(int)):
        cv2.circle(out, (int(x), int(y)), radius, (0, 255, 0), -1, cv2.LINE_AA)
        if i % 5 == 0:
            cv2.putText(out, str(i), (int(x) + 2, int(y) - 2), cv2.FONT_HERSHEY_PLAIN, 0.6, (0, 200, 255), 1, cv2.LINE_AA)
    return out
