"""What the sensor says about the face: one vocabulary, from the tracker
through the face sources to the screen."""

from __future__ import annotations

import enum


class FaceStatus(str, enum.Enum):
    TRACKING = "tracking"  # a face, points valid
    NO_FACE = "no-face"  # frames arrive, no face in them
    NO_CAMERA = "no-camera"  # the source cannot be opened (absent, busy)
    RECONNECTING = "reconnecting"  # frames stopped; reopening with back-off
    ENDED = "ended"  # a video file ended (loop=False), or the tracker closed
    OPENING = "opening"  # no frame yet

    @property
    def label(self) -> str:
        """The status in words, for the screen."""
        return _LABELS[self]


_LABELS = {
    FaceStatus.TRACKING: "tracking",
    FaceStatus.NO_FACE: "no face in view",
    FaceStatus.NO_CAMERA: "no camera",
    FaceStatus.OPENING: "opening the camera…",
    FaceStatus.RECONNECTING: "camera lost: reconnecting",
    FaceStatus.ENDED: "the video ended",
}
