"""Fixtures for the camera, tracker and model tests (imported by name).

The photos are scikit-image's public-domain samples: ``astronaut`` (NASA's
portrait of Eileen Collins: a face) and ``chelsea`` (a cat: no face). The
video is made from the astronaut: shifted, scaled and rotated frames written
with OpenCV, each frame's transform kept so tests know where the face went.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

FRAME_W, FRAME_H = 640, 480


def astronaut_bgr() -> np.ndarray:
    import skimage.data

    return np.ascontiguousarray(skimage.data.astronaut()[:, :, ::-1])


def chelsea_bgr() -> np.ndarray:
    import skimage.data

    return np.ascontiguousarray(skimage.data.chelsea()[:, :, ::-1])


@pytest.fixture(scope="session")
def bundle():
    """The installed face model bundle: built once (from the package
    registry, offline build) into the user cache dir and reused after."""
    from facevalue.engine.sensor import models

    return models.ensure_bundle(progress=False)


@dataclass(frozen=True)
class Video:
    path: Path
    transforms: list  # per frame: the 2×3 affine from photo to frame, or None for a cat frame
    fps: float


def transforms_for(n: int) -> list[np.ndarray]:
    """Shift, scale and in-plane rotation that move the face around a 640×480
    frame, as 2×3 affines from astronaut pixels to frame pixels."""
    import cv2

    out = []
    for i in range(n):
        t = i / max(n - 1, 1)
        angle = -15 + 30 * t  # degrees, counter-clockwise
        scale = 1.6 - 0.6 * t
        centre = np.array([225.0, 125.0])  # about the middle of the face in the photo
        target = np.array([240 + 160 * t, 200 + 80 * np.sin(np.pi * t)])
        m = cv2.getRotationMatrix2D(tuple(centre), angle, scale)
        m[:, 2] += target - centre
        out.append(m)
    return out


def write_video(path: Path, frames: list[np.ndarray], fps: float = 30.0) -> None:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (FRAME_W, FRAME_H))
    assert writer.isOpened(), f"OpenCV cannot write MJPG to {path}"
    for frame in frames:
        writer.write(frame)
    writer.release()


@pytest.fixture(scope="session")
def face_video(tmp_path_factory) -> Video:
    """32 frames: 30 of the astronaut moving (one second at 30 fps: about
    5 px, 1° and 2 % of scale a frame), then 2 of the cat.

    Faster motion is harder on MediaPipe's tracking: over 10 frames instead
    of 30 the mesh drifted to 0.85 eye distances off by the last frame."""
    import cv2

    photo = astronaut_bgr()
    transforms = transforms_for(30)
    frames = [cv2.warpAffine(photo, m, (FRAME_W, FRAME_H), borderValue=(40, 40, 40)) for m in transforms]
    cat = cv2.resize(chelsea_bgr(), (FRAME_W, FRAME_H))
    frames += [cat, cat]
    path = tmp_path_factory.mktemp("video") / "astronaut.avi"
    write_video(path, frames)
    return Video(path, transforms + [None, None], 30.0)
