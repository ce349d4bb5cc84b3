"""What every learner shares: the RL-Glue shape and the values it exposes.

A learner sees the state's features (binary, as their active indices) and
an action mask, and
answers with an action: ``start(x, mask)``, ``step(reward, x, mask)``,
``end(reward)``. After each call ``last`` holds what that step produced, for
the UI's plots and the session record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class StepValues:
    #: The learner's estimate for the state (and action) it is now in.
    value: float = 0.0
    #: The TD error of the update this step made (0 on ``start``).
    td_error: float = 0.0


#: A task has a handful of masks: each one's available actions, worked out once.
_AVAILABLE: dict[tuple, np.ndarray] = {}


def available_actions(mask) -> np.ndarray:
    """The indices the mask allows (a shared, read-only array)."""
    mask = np.asarray(mask)
    key = (mask.shape, mask.dtype.str, mask.tobytes())
    actions = _AVAILABLE.get(key)
    if actions is None:
        if mask.ndim != 1:
            raise ValueError(f"action mask has shape {mask.shape}: expected one flag per action")
        actions = np.flatnonzero(mask)
        if actions.size == 0:
            raise ValueError("action mask allows no action: at least one must be available")
        actions.flags.writeable = False
        if len(_AVAILABLE) < 4096:
            _AVAILABLE[key] = actions
    return actions


def epsilon_greedy(q: np.ndarray, actions: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """ε-greedy over ``actions`` only, ties broken at random."""
    if epsilon > 0.0 and rng.random() < epsilon:
        return int(actions[rng.integers(actions.size)])
    # a dozen actions: plain Python beats numpy's per-call overhead here
    values = q.tolist()
    available = actions.tolist()
    top = max([values[a] for a in available])
    best = [a for a in available if values[a] == top]
    return best[0] if len(best) == 1 else best[int(rng.integers(len(best)))]


def check_learner_settings(config) -> None:
    """The settings every learner shares: step sizes above 0, λ in [0, 1],
    γ in (0, 1], ε in [0, 1] (for a config that has them)."""
    for name in ("alpha", "alpha_v", "alpha_pi"):
        if hasattr(config, name) and not getattr(config, name) > 0:
            raise ValueError(f"{name} must be above 0, got {getattr(config, name)}")
    if not 0.0 <= config.lam <= 1.0:
        raise ValueError(f"lam must be in [0, 1], got {config.lam}")
    if not 0.0 < config.gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {config.gamma}")
    if not 0.0 <= getattr(config, "epsilon", 0.0) <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1], got {config.epsilon}")


def check_features(x: np.ndarray, size: int) -> np.ndarray:
    x = np.asarray(x)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"features must be a non-empty 1-D array of active indices, got shape {x.shape}")
    if x.dtype.kind not in "iu":
        raise ValueError(f"features must be integer indices, got dtype {x.dtype}")
    # one pass over the indices: as unsigned, a negative index is huge too
    if x.view(np.uint64).max() >= size if x.dtype == np.int64 else (x.min() < 0 or x.max() >= size):
        raise ValueError(f"feature index out of range: expected 0..{size - 1}, got {x.min()}..{x.max()}")
    return x

