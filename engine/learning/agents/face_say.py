"""Does this user's face forecast their presses better than the task features alone?

Two online logistic regressions forecast whether the user presses within the
next ``HORIZON`` steps: one from what the task agent sees (its sparse
one-hots: the object, the grip, the agent's history), one from that and the
face's expression coordinates (``ExpressionBasis``' few components: dense,
so a handful of weights learn what this user's face means). Each is scored
on a step before it learns from it, so its summed log-loss is a fair test of
what its inputs tell about the presses to come. ``say`` is 0 until the face's
forecast beats the task's by ``MARGIN`` of its loss, then 1 (in between,
linear): the face earns its say with this user, or the agent acts as the
task agent would. Both losses start at ``PRIOR`` nats, so that a few lucky
steps do not decide it.
"""

from __future__ import annotations

from collections import deque

import numpy as np

HORIZON = 3


class PressForecast:
    """One forecaster: sparse binary inputs (and, given ``dense``, that many dense ones)."""

    RATE = 0.1

    def __init__(self, n_features: int, dense: int = 0) -> None:
        self.w = np.zeros(n_features)
        self.v = np.zeros(dense)
        self.bias = 0.0
        self.loss = 0.0
        self._pending: deque = deque()  # [sparse, dense, p, pressed since] of the last HORIZON steps

    def see(self, x: np.ndarray, f: np.ndarray | None, pressed: bool) -> None:
        """This step's inputs, and whether the tick that brought them brought a press."""
        self._mark(pressed)
        if len(self._pending) == HORIZON:
            self._resolve(self._pending.popleft())
        z = self.w[x].sum() + self.bias + (0.0 if f is None else float(self.v @ f))
        self._pending.append([x, f, 1.0 / (1.0 + np.exp(-np.clip(z, -30, 30))), False])

    def end(self, pressed: bool) -> None:
        self._mark(pressed)
        while self._pending:
            self._resolve(self._pending.popleft())

    def _mark(self, pressed: bool) -> None:
        if pressed:
            for item in self._pending:
                item[3] = True

    def _resolve(self, item) -> None:
        x, f, p, y = item
        p = min(max(p, 1e-6), 1 - 1e-6)
        self.loss -= np.log(p) if y else np.log(1 - p)
        error = float(y) - p
        self.w[x] += self.RATE * error / max(x.size, 1)
        if f is not None:
            self.v += self.RATE * error * f / f.size
        self.bias += self.RATE * error


class FaceForecast:
    PRIOR = 5.0
    MARGIN = 0.005

    def __init__(self, n_task_features: int, components: int) -> None:
        self.task = PressForecast(n_task_features)
        self.face = PressForecast(n_task_features, dense=components)

    def see(self, task_x: np.ndarray, face: np.ndarray | None, pressed: bool) -> None:
        """One step: the task agent's active features, the face's coordinates (None: no face)."""
        self.task.see(task_x, None, pressed)
        self.face.see(task_x, None if face is None else np.clip(face, -4.0, 4.0), pressed)

    def end(self, pressed: bool) -> None:
        self.task.end(pressed)
        self.face.end(pressed)

    @property
    def say(self) -> float:
        cut = 1.0 - (self.face.loss + self.PRIOR) / (self.task.loss + self.PRIOR)
        return float(np.clip(cut / self.MARGIN, 0.0, 1.0))
