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
scaled form is folded back (``u ← w``, ``z ← e``): every ~130 steps at
γλ = 0.9, and memory never grows. A fold touches only the weights whose trace
has been set since the episode began; the rest have z = 0, for which folding
changes nothing.
"""

from __future__ import annotations

import numpy as np

#: Fold when c drops below this: keeps |S·z| (and so the rounding error in
#: w = u + S·z) within ~1e6 of the weights' own scale.
_FOLD_BELOW = 1e-6


class TracedWeights:
    """Weights over ``n_features`` binary features for each of ``n_outputs``
    outputs (actions; 1 for a state-value critic), with accumulating traces.

    ``u`` and ``z`` are stored interleaved, one row per feature, so reading
    every action's value for a state is one gather of rows. Indices passed in
    one call must be distinct (every feature set in ``engine.learning.features``
    produces distinct indices).
    """

    def __init__(self, n_features: int, n_outputs: int, decay: float, replacing: bool = False) -> None:
        if not 0.0 <= decay <= 1.0:
            raise ValueError(f"trace decay γλ must be in [0, 1], got {decay}")
        #: Replacing traces (e ← max(γλe, x), Eq. 2.5 of the thesis) instead of
        #: accumulating ones: a state repeated while waiting is not blamed
        #: many times over for one press.
        self.replacing = replacing
        self.n_features = n_features
        self.n_outputs = n_outputs
        self.decay = float(decay)
        self._uz = np.zeros((n_features, 2, n_outputs))
        self._rows = self._uz.reshape(n_features, 2 * n_outputs)
        self._flat = self._uz.reshape(-1)  # u of (i, k) at i·2n + k, z n further
        self._ones: dict[int, np.ndarray] = {}
        #: True at the positions (of u, as ``positions`` gives them) whose
        #: trace has been set since the episode began: all a fold must touch.
        self._traced = np.zeros(self._flat.size, dtype=bool)
        self.c = 1.0
        self.s = 0.0

    def _sum_rows(self, idx: np.ndarray) -> np.ndarray:
        ones = self._ones.get(idx.size)
        if ones is None:
            ones = self._ones[idx.size] = np.ones(idx.size)
        return ones @ self._rows.take(idx, axis=0)

    def values(self, idx: np.ndarray) -> np.ndarray:
        """``w_k·x`` for every output k, ``x`` the features active at ``idx``."""
        r = self._sum_rows(idx)
        n = self.n_outputs
        return r[:n] + self.s * r[n:]

    def positions(self, idx: np.ndarray, output: int = 0) -> np.ndarray:
        """Where ``output``'s weights for the features ``idx`` are stored: what
        ``value`` and ``update`` take, computed once for both."""
        return idx * (2 * self.n_outputs) + output

    @staticmethod
    def norm(at: np.ndarray) -> int:
        """What the step size is divided by: the number of active features."""
        return at.size

    def value(self, at: np.ndarray) -> float:
        """``w·x`` for one output, ``at`` from ``positions``."""
        flat = self._flat
        return float(flat[at].sum() + self.s * flat[at + self.n_outputs].sum())

    def update(self, at: np.ndarray, step: float) -> None:
        """``e ← γλe + x;  w ← w + step·e`` for the features and output at
        ``at`` (from ``positions``); ``step`` is αδ. (Replacing: e ← max(γλe, x),
        which for binary x sets the active entries to 1.)"""
        flat = self._flat
        if self.decay == 0.0:  # the trace is x alone: a plain sparse update
            flat[at] += step
            return
        self.c *= self.decay
        if self.c < _FOLD_BELOW:
            self.fold()
        inv = 1.0 / self.c
        self._traced[at] = True
        if self.replacing:
            z_at = at + self.n_outputs
            flat[at] -= self.s * (inv - flat[z_at])
            flat[z_at] = inv
        else:
            flat[at] -= self.s * inv
            flat[at + self.n_outputs] += inv
        self.s += step * self.c

    def td_update(self, at: np.ndarray, target: float, alpha: float | np.ndarray) -> float:
        """One TD step for the features at ``at``: δ = target − w·x, then
        ``update(at, alpha·δ)``; returns δ. (Fused: each weight is read once.)
        ``alpha`` may be one step size per feature (``_td_update_per_feature``)."""
        if isinstance(alpha, np.ndarray):
            return self._td_update_per_feature(at, target, alpha)
        flat, n = self._flat, self.n_outputs
        z_at = at + n
        u, z = flat[at], flat[z_at]
        delta = target - (u.sum() + self.s * z.sum())
        step = alpha * delta
        if self.decay == 0.0:
            flat[at] = u + step
            return float(delta)
        self.c *= self.decay
        if self.c < _FOLD_BELOW:
            self.fold()
            u, z = flat[at], flat[z_at]
        inv = 1.0 / self.c
        self._traced[at] = True
        if self.replacing:
            flat[at] = u - self.s * (inv - z)
            flat[z_at] = inv
        else:
            flat[at] = u - self.s * inv
            flat[z_at] = z + inv
        self.s += step * self.c
        return float(delta)

    def _td_update_per_feature(self, at: np.ndarray, target: float, alpha: np.ndarray) -> float:
        """``td_update`` with a step size per feature: the trace carries it
        (``e ← γλe + αᵢxᵢ``, replacing: ``eᵢ ← αᵢ``) and ``w ← w + δe``. A
        learner must pass arrays on every update, and each feature's αᵢ must
        stay the same from step to step (each part's own share)."""
        flat, n = self._flat, self.n_outputs
        z_at = at + n
        u, z = flat[at], flat[z_at]
        delta = target - (u.sum() + self.s * z.sum())
        if self.decay == 0.0:
            flat[at] = u + alpha * delta
            return float(delta)
        self.c *= self.decay
        if self.c < _FOLD_BELOW:
            self.fold()
            u, z = flat[at], flat[z_at]
        scaled = alpha / self.c
        self._traced[at] = True
        if self.replacing:
            flat[at] = u - self.s * (scaled - z)
            flat[z_at] = scaled
        else:
            flat[at] = u - self.s * scaled
            flat[z_at] = z + scaled
        self.s += delta * self.c
        return float(delta)

    def fold(self) -> None:
        """Back to unscaled form (u = w, z = e, c = 1, S = 0)."""
        self._fold(np.flatnonzero(self._traced))

    def _fold(self, at: np.ndarray) -> None:
        if 8 * at.size > self._flat.size:  # a gather would cost more than a dense pass
            if self.s:
                self._uz[:, 0, :] += self.s * self._uz[:, 1, :]
            if self.c != 1.0:
                self._uz[:, 1, :] *= self.c
        else:
            flat, z_at = self._flat, at + self.n_outputs
            z = flat[z_at]
            if self.s:
                flat[at] += self.s * z
            if self.c != 1.0:
                flat[z_at] = self.c * z
        self.c = 1.0
        self.s = 0.0

    def clear_traces(self) -> None:
        """End of an episode: keep the weights, forget the trace."""
        at = np.flatnonzero(self._traced)
        self._fold(at)
        self._flat[at + self.n_outputs] = 0.0  # no other trace is non-zero
        self._traced[at] = False

    @property
    def weights(self) -> np.ndarray:
        """Shape (n_features, n_outputs)."""
        return self._uz[:, 0, :] + self.s * self._uz[:, 1, :]

    @property
    def trace(self) -> np.ndarray:
        return self.c * self._uz[:, 1, :]

    def set_weights(self, w: np.ndarray) -> None:
        w = np.asarray(w, dtype=np.float64)
        if w.shape != (self.n_features, self.n_outputs):
            raise ValueError(f"weights have shape {w.shape}, expected {(self.n_features, self.n_outputs)}")
        self.clear_traces()
        self._uz[:, 0, :] = w
