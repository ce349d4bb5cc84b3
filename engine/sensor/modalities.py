"""What the camera can keep of a person's body language: the registry of
modalities (issue 25).

Each modality is one part of the agent's state, a fixed-length vector of
named numbers a frame (NaN when the frame has none of it: no face, no
body). ``face`` is the 68 landmarks the agent has always had; the others
are read from the same frame and the same face mesh by the readers named
in ``reader`` (a dotted path, imported only when asked for). ``models``
are the bundles a modality needs (``facevalue models install``): the
camera worker loads only those a session's modalities need.

A reader is made with no arguments and called once a frame, in time order:
``reader(image, mesh) -> vector``, with ``image`` the H×W×3 uint8 BGR
frame (or ``None``) and ``mesh`` the face mesh ``Landmarker.detect_mesh``
gave for it ((478, 3) pixels, or ``None``: no face); the vector is float64
of ``len(fields)``, all NaN when the frame has none of the modality. A
reader that keeps state between frames (motion) has ``reset()``, called at
a session's start. The camera worker runs a ``held`` modality's reader (the
body's: pose, hands) on fewer frames than the face and holds its last
reading between (``tracker.BODY_PERIOD_S``): the body moves slowly, and
each of those readers costs more than the face and its other readers
together.

Cheap to import (no numpy): ``--help`` and the command line's checks read it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Modality:
    name: str
    #: One line for ``--help``.
    help: str
    #: The vector's entries, in order (empty for ``face``: the 68 points).
    fields: tuple[str, ...]
    #: The model bundles the camera worker needs for it.
    models: tuple[str, ...]
    #: ``module:callable`` making a reader (``None`` for ``face``).
    reader: str | None = None
    #: Whether the camera worker may run the reader on fewer frames and hold
    #: its last reading between (``tracker.TrackerConfig.body_period_s``).
    held: bool = False


MODALITIES: dict[str, Modality] = {m.name: m for m in (
    Modality("face", "the 68 facial landmarks (the thesis' state)", (), ("face",)),
    Modality("head", "head pose: yaw, pitch, roll (radians) and distance (log scale; + leaning in)",
             ("yaw", "pitch", "roll", "distance"), ("face",), "engine.sensor.head_pose:HeadPoseReader"),
    Modality("gaze", "where the eyes look: the irises' offset in the eyes (eye widths; + right, + down)",
             ("gaze_x", "gaze_y"), ("attention",), "engine.sensor.gaze:GazeReader"),
    Modality("motion", "face motion: optical flow in regions anchored on the landmarks, head motion removed",
             ("brows_dx", "brows_dy", "glabella_dx", "glabella_dy", "eye_corners_dx", "eye_corners_dy",
              "mouth_corners_dx", "mouth_corners_dy", "lips_dx", "lips_dy"),
             ("face",), "engine.sensor.face_motion:FaceMotionReader"),
    Modality("pose", "upper body: shoulder tilt, shoulder width (leaning) and the head against the shoulders",
             ("shoulder_tilt", "shoulder_width", "head_x", "head_y"), ("pose",), "engine.sensor.body:PoseReader",
             held=True),
    Modality("hands", "hands: whether one is raised, and its distance from the face and from the mouth (face widths)",
             ("raised", "to_face", "to_mouth"), ("hands",), "engine.sensor.body:HandsReader",
             held=True),
)}

#: What every agent was selected with until issue 25: the face alone.
DEFAULT_MODALITIES = ("face",)


def parse_modalities(text: str) -> tuple[str, ...]:
    """``"face,head"`` -> ``("face", "head")``, in the registry's order; a
    clear error naming an unknown one."""
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names:
        raise ValueError(f"no modality in {text!r}: expected a comma-separated list of {', '.join(MODALITIES)}")
    unknown = [n for n in names if n not in MODALITIES]
    if unknown:
        raise ValueError(f"unknown modality {unknown[0]!r}: expected a comma-separated list of {', '.join(MODALITIES)}")
    return tuple(n for n in MODALITIES if n in names)


def models_for(modalities) -> tuple[str, ...]:
    """The bundles the camera worker must load for ``modalities``."""
    needed = {model for name in modalities for model in MODALITIES[name].models}
    return tuple(sorted(needed))
