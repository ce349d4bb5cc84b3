"""Faces for simulated users: a neutral face with its own proportions, the
muscle movements that make expressions, and the camera's view of the head.

Movements are "action units" in the spirit of FACS, each a displacement of
some of the 68 iBUG points, scaled so that the point that moves most moves
by 1 inter-ocular distance (IOD): a user's cue of amplitude 0.05 moves its
main point by 0.05 IOD, about what a real expression does.
"""

from __future__ import annotations

import numpy as np

from ...landmarks import (
    BROW_LEFT,
    BROW_RIGHT,
    EYE_LEFT,
    EYE_RIGHT,
    JAW,
    MOUTH_INNER,
    MOUTH_OUTER,
    interocular,
    template_face,
)


def _unit(moves: dict[int, tuple[float, float]]) -> np.ndarray:
    d = np.zeros((68, 2))
    for i, v in moves.items():
        d[i] = v
    return d / np.linalg.norm(d, axis=1).max()


# x right, y down, in IOD. Left/right are the image's.
ACTION_UNITS: dict[str, np.ndarray] = {
    # lip corner puller: corners up and out, lips stretch
    "smile": _unit({48: (-0.35, -0.35), 54: (0.35, -0.35), 49: (-0.15, -0.2), 53: (0.15, -0.2),
                    59: (-0.15, -0.1), 55: (0.15, -0.1), 60: (-0.25, -0.25), 64: (0.25, -0.25),
                    50: (0, -0.05), 52: (0, -0.05), 57: (0, 0.05), 58: (0, 0.03), 56: (0, 0.03)}),
    # lip corner depressor: corners down
    "frown_mouth": _unit({48: (0.05, 0.35), 54: (-0.05, 0.35), 59: (0, 0.2), 55: (0, 0.2),
                          60: (0, 0.25), 64: (0, 0.25), 49: (0, 0.1), 53: (0, 0.1)}),
    # brow lowerer: inner brows down and together
    "brow_lower": _unit({19: (0.05, 0.25), 20: (0.15, 0.35), 21: (0.25, 0.4), 22: (-0.25, 0.4),
                         23: (-0.15, 0.35), 24: (-0.05, 0.25), 17: (0, 0.1), 26: (0, 0.1)}),
    # brow raiser: whole brow up
    "brow_raise": _unit({**{i: (0.0, -0.4) for i in BROW_LEFT + BROW_RIGHT},
                         37: (0, -0.08), 38: (0, -0.08), 43: (0, -0.08), 44: (0, -0.08)}),
    # lip pressor: lips tight and thin, corners slightly out (the "tight smile")
    "lip_press": _unit({50: (0, 0.12), 51: (0, 0.15), 52: (0, 0.12), 56: (0, -0.12), 57: (0, -0.15),
                        58: (0, -0.12), 61: (0, 0.05), 62: (0, 0.05), 63: (0, 0.05), 65: (0, -0.05),
                        66: (0, -0.05), 67: (0, -0.05), 48: (-0.1, -0.05), 54: (0.1, -0.05)}),
    # lid tightener: squint
    "squint": _unit({37: (0, 0.12), 38: (0, 0.12), 43: (0, 0.12), 44: (0, 0.12),
                     40: (0, -0.08), 41: (0, -0.08), 46: (0, -0.08), 47: (0, -0.08)}),
    # jaw drop / mouth open
    "mouth_open": _unit({**{i: (0, 0.5) for i in (55, 56, 57, 58, 59, 65, 66, 67)},
                         **{i: (0, 0.5 * abs(8 - i) / 8 + 0.25) for i in JAW[4:13]}}),
}

#: Closing the eyes (the upper lids fall ~0.07 IOD), a movement no user
#: controls as a cue.
BLINK = 0.07 * _unit({37: (0, 0.1), 38: (0, 0.1), 43: (0, 0.1), 44: (0, 0.1),
               40: (0, -0.03), 41: (0, -0.03), 46: (0, -0.03), 47: (0, -0.03)})


def neutral_face(rng: np.random.Generator, variation: float = 0.04) -> np.ndarray:
    """A neutral face with its own proportions, in IOD units centred on 0.

    Each part (brows, eyes, nose, mouth, jaw) is shifted and stretched by a
    few per cent, and the face as a whole is made wider or longer.
    """
    face = template_face()
    face = (face - face.mean(axis=0)) / interocular(face)
    parts = [BROW_LEFT + BROW_RIGHT, EYE_LEFT + EYE_RIGHT, tuple(range(27, 36)), MOUTH_OUTER + MOUTH_INNER, JAW]
    for part in parts:
        idx = list(part)
        centre = face[idx].mean(axis=0)
        stretch = 1 + rng.normal(0, variation, 2)
        shift = rng.normal(0, variation, 2)
        face[idx] = (face[idx] - centre) * stretch + centre + shift
    face *= 1 + rng.normal(0, variation, 2)
    return face


def head_pose(face: np.ndarray, centre, scale: float, roll: float) -> np.ndarray:
    """Places an IOD-unit face in the image: rotate by ``roll`` radians,
    scale to pixels, move to ``centre``."""
    c, s = np.cos(roll), np.sin(roll)
    rotation = np.array([[c, -s], [s, c]])
    return face @ rotation.T * scale + np.asarray(centre)
