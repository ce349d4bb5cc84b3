"""``facevalue bench tracker``: how fast the face sensor is, as JSON.

Three measurements on 640×480 frames made from a real photo (scikit-image's
astronaut unless ``image`` is given), shifted a little from frame to frame
so the landmarker tracks rather than sees one still image:

1. ``detect_for_video`` alone (MediaPipe's call, the image already wrapped);
2. the whole path the step loop uses: BGR frame -> ``Landmarker.detect`` ->
   68 points -> ``FaceFeatures`` (9201), with RSS before and after;
3. the reader thread's CPU share while a consumer takes every frame of an
   MJPG file played at 30 fps (a stand-in for a webcam's stream).

``bench_modalities`` instead times the camera worker's frame for a set of
modalities (``--modalities``): ``Landmarker.sense``, the face landmarker
and each modality's reader, on the same frames; its mean, median and p95
are over every frame, including those on which the body's held readers
ran (``--body-period``).
"""

from __future__ import annotations

import os
import platform
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

W, H = 640, 480


def _rss_mb() -> float | None:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, AttributeError):
        return None


def _photo(image: str | None) -> np.ndarray:
    import cv2

    if image is not None:
        photo = cv2.imread(str(image), cv2.IMREAD_COLOR)
        if photo is None:
            raise ValueError(f"cannot read image {image!r}: expected a photo with a face")
        return photo
    try:
        import skimage.data
    except ImportError:
        raise ValueError("the default photo comes from scikit-image: install it, or pass --image PATH") from None
    return np.ascontiguousarray(skimage.data.astronaut()[:, :, ::-1])


def make_frames(photo: np.ndarray, n: int = 32, seed: int = 0) -> list[np.ndarray]:
    """``n`` 640×480 frames of ``photo`` fitted to the frame height, each
    shifted by a few pixels (a head that is never quite still)."""
    import cv2

    rng = np.random.default_rng(seed)
    scale = H / photo.shape[0]
    frames = []
    for _ in range(n):
        dx, dy = rng.uniform(-6, 6, size=2)
        m = np.array([[scale, 0, (W - photo.shape[1] * scale) / 2 + dx], [0, scale, dy]])
        frames.append(cv2.warpAffine(photo, m, (W, H), borderValue=(40, 40, 40)))
    return frames


def _stats(ms: list[float]) -> dict:
    a = np.asarray(ms)
    return {"median_ms": round(float(np.median(a)), 3), "p95_ms": round(float(np.percentile(a, 95)), 3), "frames": len(a)}


def bench_tracker(frames: int = 10000, detect_frames: int = 2000, image: str | None = None,
                  cpu_seconds: float = 5.0, model_path: str | None = None) -> dict:  # fmt: skip
    import mediapipe as mp

    from ..sensor.camera import Camera, CameraConfig
    from ..learning.features import FaceFeatures
    from ..sensor.tracker import Landmarker, TrackerConfig

    if frames < 1 or detect_frames < 1:
        raise ValueError(f"frames={frames}, detect_frames={detect_frames}: expected at least 1 each")
    clips = make_frames(_photo(image))
    config = TrackerConfig(model_path=model_path)
    result: dict = {
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(), "python": platform.python_version()},
        "frame": f"{W}x{H}",
    }

    with Landmarker(config, progress=True) as landmarker:
        from ..sensor import models

        info = models.installed()
        result["model"] = landmarker.model_path if info is None or info.path != landmarker.model_path else f"{info.source}: {info.path}"
        # 1. detect_for_video alone.
        images = [mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(f[:, :, ::-1])) for f in clips]
        raw = landmarker._landmarker  # the MediaPipe object itself
        found, ms = 0, []
        for i in range(detect_frames + 30):
            start = time.perf_counter()
            out = raw.detect_for_video(images[i % len(images)], landmarker.timestamp_ms(i / 30))
            elapsed = (time.perf_counter() - start) * 1000
            if i >= 30:  # the first calls warm caches and the detector
                ms.append(elapsed)
                found += bool(out.face_landmarks)
        result["detect_for_video"] = {**_stats(ms), "face_found": round(found / len(ms), 4)}

        # 2. The whole path, with memory.
        features = FaceFeatures()
        for i in range(30):
            features(landmarker.detect(clips[i % len(clips)], 1000 + i / 30))
        rss = {"before_mb": _rss_mb()}
        ms, feature_ms, found = [], [], 0
        marks = {frames // 10, frames // 2}
        t0 = 2000.0
        for i in range(frames):
            start = time.perf_counter()
            points = landmarker.detect(clips[i % len(clips)], t0 + i / 30)
            mid = time.perf_counter()
            features(points)
            end = time.perf_counter()
            ms.append((end - start) * 1000)
            feature_ms.append((end - mid) * 1000)
            found += points is not None
            if i + 1 in marks:
                rss[f"after_{i + 1}_mb"] = _rss_mb()
        rss[f"after_{frames}_mb"] = _rss_mb()
        result["whole_path"] = {**_stats(ms), "features_median_ms": round(float(np.median(feature_ms)), 3), "face_found": round(found / frames, 4)}
        result["rss"] = {k: (round(v, 1) if v is not None else None) for k, v in rss.items()}

    # 3. The reader thread at 30 fps.
    result["reader_30fps"] = _reader_cpu(clips, cpu_seconds, Camera, CameraConfig)
    result["targets"] = {
        "detect_median_ms<=5": result["detect_for_video"]["median_ms"] <= 5.0,
        "whole_path_median_ms<=6": result["whole_path"]["median_ms"] <= 6.0,
    }
    return result


def _reader_cpu(clips, seconds: float, Camera, CameraConfig) -> dict:
    import cv2

    with tempfile.TemporaryDirectory(prefix="facevalue-bench-") as tmp:
        path = Path(tmp) / "clip.avi"
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (W, H))
        for i in range(90):
            writer.write(clips[i % len(clips)])
        writer.release()
        taken = 0
        stop = threading.Event()
        with Camera(path, CameraConfig(realtime=True, fps=30.0, loop=True)) as camera:

            def consume():
                nonlocal taken
                while not stop.is_set():
                    if camera.read(timeout=1.0) is not None:
                        taken += 1

            consumer = threading.Thread(target=consume, daemon=True)
            camera.read(timeout=5.0)  # opened and running
            cpu0, wall0, taken0 = camera.reader_cpu_s, time.monotonic(), taken
            consumer.start()
            time.sleep(seconds)
            cpu1, wall1, taken1 = camera.reader_cpu_s, time.monotonic(), taken
            stop.set()
            consumer.join(timeout=5)
    wall = wall1 - wall0
    return {
        "source": "MJPG file paced at 30 fps, every frame decoded",
        "cpu_share": round((cpu1 - cpu0) / wall, 4),
        "frames_per_s": round((taken1 - taken0) / wall, 1),
        "seconds": round(wall, 2),
    }


def bench_modalities(modalities, frames: int = 500, image: str | None = None, model_path: str | None = None,
                     body_period_s: float | None = None) -> dict:  # fmt: skip
    """The camera worker's ms a frame for ``modalities`` (``Landmarker.sense``
    on 640×480 frames of the photo, 30 fps apart), with each reader's share
    and how often each modality was sensed (its vector finite).

    The body's readers (pose, hands) run on some frames only and hold their
    reading on the others (``tracker.BODY_PERIOD_S``, or ``body_period_s``;
    0: every frame), so the frames differ in cost: ``mean_ms``, ``median_ms``
    and ``p95_ms`` are over every frame, those that ran them and those that
    did not. ``readers_median_ms`` is each reader's median over the frames
    it ran on, ``readers_mean_ms`` its time over all frames a frame, and
    ``readers_ran`` the share of frames it ran on."""
    from ..sensor.tracker import BODY_PERIOD_S, Landmarker, TrackerConfig, check_modalities

    if frames < 1:
        raise ValueError(f"frames={frames}: expected at least 1")
    if body_period_s is None:
        body_period_s = BODY_PERIOD_S
    if not body_period_s >= 0:
        raise ValueError(f"body_period_s={body_period_s}: expected 0 (every frame) or more seconds")
    modalities = check_modalities(modalities)
    clips = make_frames(_photo(image))
    config = TrackerConfig(model_path=model_path, body_period_s=body_period_s)
    with Landmarker(config, progress=True, modalities=modalities) as landmarker:
        spent: dict[str, list[float]] = {name: [] for name in landmarker.readers}
        ran: dict[str, list[bool]] = {name: [] for name in landmarker.readers}

        def timed(name, read):
            def run(frame, mesh):
                start = time.perf_counter()
                try:
                    return read(frame, mesh)
                finally:
                    spent[name][-1] += (time.perf_counter() - start) * 1000
                    ran[name][-1] = True

            return run

        def new_frame():
            for name in spent:
                spent[name].append(0.0)
                ran[name].append(False)

        landmarker.readers = {name: timed(name, read) for name, read in landmarker.readers.items()}
        for i in range(30):  # warm caches, detectors and trackers
            new_frame()
            landmarker.sense(clips[i % len(clips)], i / 30)
        for name in spent:
            spent[name].clear()
            ran[name].clear()
        ms, sensed, faces = [], {name: 0 for name in spent}, 0
        for i in range(frames):
            new_frame()
            start = time.perf_counter()
            points, vectors = landmarker.sense(clips[i % len(clips)], 1000 + i / 30)
            ms.append((time.perf_counter() - start) * 1000)
            faces += points is not None
            for name, vector in vectors.items():
                sensed[name] += bool(np.isfinite(vector).all())
        readers_ms = {name: round(float(np.median(np.asarray(t)[ran[name]])), 3) if any(ran[name]) else None
                      for name, t in spent.items()}  # fmt: skip
        face_ms = np.asarray(ms) - np.sum([spent[name] for name in spent], axis=0) if spent else np.asarray(ms)
        return {
            "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
                        "python": platform.python_version(), "load_1min": round(os.getloadavg()[0], 2)},
            "frame": f"{W}x{H}",
            "modalities": list(modalities),
            "bundles": list(landmarker.bundles),
            "body_period_s": body_period_s,
            "held": sorted(landmarker.held),
            "mean_ms": round(float(np.mean(ms)), 3),
            **_stats(ms),
            "face_landmarker_median_ms": round(float(np.median(face_ms)), 3),
            "readers_median_ms": readers_ms,
            "readers_mean_ms": {name: round(float(np.mean(t)), 3) for name, t in spent.items()},
            "readers_ran": {name: round(float(np.mean(r)), 4) for name, r in ran.items()},
            "sensed": {"face": round(faces / frames, 4), **{name: round(n / frames, 4) for name, n in sensed.items()}},
        }  # fmt: skip
