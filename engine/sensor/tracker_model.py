"""What the tracker makes of a simulated face, without the tracker
(``--sensor tracker-model``): the direct path's landmarks, each movement
replaced by what MediaPipe reported for it from a rendered image.

A simulated face is its neutral face plus a sum of movements: the action
units (``ACTION_UNITS``) and the blink, each times a coefficient. Shown to
the renderer and the tracker (``facevalue bench sensor``), a unit comes
back as another displacement of the 68 points: part of it (the *recovered
share*), other points moved with it (the *residual*), for some the wrong
way. ``FIELDS`` holds that displacement per unit, the mean over the
bench's users. The model is linear in the coefficients (a cue twice as
strong comes back twice as strong, which the tracker only roughly does).

Two more things were measured in sessions (head motion and the webcam's
drift included), and are in the model:

- the tracker *lags*: what it reports at a step is ``LAG`` of the way back
  to the face (and head) of the step before;
- its error about that is not independent per point but moves the points
  together, in a few patterns (``NOISE_COMPONENTS`` and ``NOISE_SD``; 16
  carry nearly all of it), a little correlated from step to step
  (``NOISE_LAG1``), plus a small independent rest.

``ModelledWebcam`` is a session's ``camera`` (as ``SimulatedWebcam`` is).
It reads the user's face (``user.pose``), takes its movements apart, puts
the tracker's version of each together, lags it, adds the tracker's error
in place of the user's own landmark noise, and places the head.
"""

from __future__ import annotations

import numpy as np

from . import tracker_fields


def movements() -> dict[str, np.ndarray]:
    """The movements a simulated face is made of: the action units and a
    blink, each scaled so that its main point moves 1 IOD."""
    from ..world.users.face import ACTION_UNITS, BLINK

    return {**ACTION_UNITS, "blink": BLINK / np.linalg.norm(BLINK, axis=1).max()}


class TrackerModel:
    """The deterministic part: ``fields`` per movement (``{name: (68, 2)}``,
    IOD per IOD) and the ``lag``."""

    def __init__(self, fields: dict | None = None, lag: float | None = None) -> None:
        fields = tracker_fields.FIELDS if fields is None else fields
        units = movements()
        missing = sorted(set(units) - set(fields))
        if missing:
            raise ValueError(f"the tracker model has no field for {', '.join(missing)}: "
                             "measure them with facevalue bench sensor --json")
        basis = np.stack([units[n].ravel() for n in units], axis=1)  # (136, movements)
        self._unmix = np.linalg.pinv(basis)  # a displacement -> each movement's coefficient
        self._fields = np.stack([np.asarray(fields[n], dtype=np.float64).ravel() for n in units], axis=1)
        self.lag = tracker_fields.LAG if lag is None else lag

    def coefficients(self, face: np.ndarray, neutral: np.ndarray) -> np.ndarray:
        return self._unmix @ (np.asarray(face) - neutral).ravel()

    def face(self, coefficients: np.ndarray, neutral: np.ndarray) -> np.ndarray:
        """The face (IOD units) the tracker reports for these movements."""
        return neutral + (self._fields @ coefficients).reshape(-1, 2)

    def state(self, pose, neutral: np.ndarray) -> np.ndarray:
        """What the lag mixes: the movements and the head (centre, scale, roll)."""
        return np.concatenate([self.coefficients(pose.face, neutral), pose.centre, [pose.scale, pose.roll]])

    def points(self, state: np.ndarray, previous: np.ndarray | None, neutral: np.ndarray, face_px: float,
               error: np.ndarray | None = None) -> np.ndarray:
        """Pixels of what the tracker reports for ``state`` after ``previous``
        (``None``: the first frame), with ``error`` (IOD, the face's frame) added."""
        from ..world.users.face import head_pose

        if previous is not None:
            state = (1 - self.lag) * state + self.lag * previous
        n = self._fields.shape[1]
        face = self.face(state[:n], neutral)
        if error is not None:
            face = face + error
        centre, scale, roll = state[n:n + 2], state[n + 2], state[n + 3]
        return head_pose(face, centre, face_px * scale, roll)


class ModelledWebcam:
    """A session's ``camera``: ``user``'s face as the tracker would report it."""

    def __init__(self, seed: np.random.SeedSequence, model: TrackerModel | None = None) -> None:
        self.model = model or TrackerModel()
        self._noise = np.asarray(tracker_fields.NOISE_SD)[:, None] * np.asarray(tracker_fields.NOISE_COMPONENTS)
        self._z = np.zeros(len(tracker_fields.NOISE_SD))
        self._previous: np.ndarray | None = None
        self.rng = np.random.default_rng(seed)
        self.frames = 0
        self.no_face_frames = 0

    def __call__(self, user) -> np.ndarray:
        rng, rho = self.rng, tracker_fields.NOISE_LAG1
        self._z = rho * self._z + np.sqrt(1 - rho**2) * rng.standard_normal(len(self._z))
        error = (self._z @ self._noise).reshape(-1, 2) + rng.normal(0, tracker_fields.NOISE_REST_SD, user.neutral.shape)
        state = self.model.state(user.pose, user.neutral)
        points = self.model.points(state, self._previous, user.neutral, user.config.face_px, error)
        self._previous = state
        self.frames += 1
        return points
