"""Linear weights with accumulating eligibility traces, at sparse cost.

A dense trace makes every step touch every weight (10 actions × 9201
features): about 5,000 steps/s in numpy. This keeps the exact accumulating
trace of Sutton & Barto, ``e ← γλe + x;  w ← w + αδe``, but touches only the
active features, by storing both vectors scaled:

* the true trace is ``e = c · z``, where ``c`` is ``(γλ)^t``: decaying every
  trace is one scalar multiply, and adding ``x`` adds ``1/c`` to ``z[x]``;
* the true weights are ``w = u + S · z``, where ``S`` sums ``αδc`` over the
  steps: a weight update is one scalar add. Before ``z[x]`` changes, ``u[x]``
  absorbs the change so ``w`` stays put.

When ``c`` gets small (``1/c`` would cost precision) or an episode ends, the
scaled form is folded back (``u ← w``, ``z ← e``): one dense pass every ~130
steps at γλ = 0.9, and memory never grows.
"""

from __future__ import annotations

import numpy as np

#: Fold when c drops below this: keeps |S·z| (and so the rounding error in
#: w = u + S·z) within ~1e6 of the weights' own scale.
_FOLD_BELOW = 1e-6


class TracedWeights:
    """Weights over ``size`` binary features with an accumulating trace.

    Indices passed in one call must be distinct (every feature set in
    ``engine.features`` produces distinct indices).
    """

    def __init__(self, size: int, decay: float, init: float = 0.0) -> None:
        if not 0.0 <= decay <= 1.0:
            raise ValueError(f"trace decay γλ must be in [0, 1], got {decay}")
        self.size = size
        self.decay = float(decay)
        self.u = np.full(size, float(init))
        self.z = np.zeros(size)
        self.c = 1.0
        self.s = 0.0

    def value(self, idx: np.ndarray) -> float:
        """``w·x`` for the binary feature vector whose active indices are ``idx``."""
        return float(self.u[idx].sum() + self.s * self.z[idx].sum())

    def values(self, idx: np.ndarray) -> np.ndarray:
        """``w·x`` for each row of an index matrix."""
        return self.u[idx].sum(axis=-1) + self.s * self.z[idx].sum(axis=-1)

    def update(self, idx: np.ndarray, step: float) -> None:
        """``e ← γλe + x(idx);  w ← w + step·e`` (``step`` is αδ)."""
        if self.decay == 0.0:  # the trace is x alone: a plain sparse update
            self.u[idx] += step
            return
        self.c *= self.decay
        if self.c < _FOLD_BELOW:
            self._fold()
        inv = 1.0 / self.c
        self.u[idx] -= self.s * inv
        self.z[idx] += inv
        self.s += step * self.c

    def _fold(self) -> None:
        if self.s:
            self.u += self.s * self.z
        self.z *= self.c
        self.c = 1.0
        self.s = 0.0

    def clear_traces(self) -> None:
        """End of an episode: keep the weights, forget the trace."""
        if self.s:
            self.u += self.s * self.z
        self.z[:] = 0.0
        self.c = 1.0
        self.s = 0.0

    @property
    def weights(self) -> np.ndarray:
        return self.u + self.s * self.z

    @property
    def trace(self) -> np.ndarray:
        return self.c * self.z

    def set_weights(self, w: np.ndarray) -> None:
        w = np.asarray(w, dtype=np.float64)
        if w.shape != (self.size,):
            raise ValueError(f"weights have {w.size} entries, expected {self.size}")
        self.clear_traces()
        self.u[:] = w
