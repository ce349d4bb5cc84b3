"""Several sparse feature sets as one."""

from __future__ import annotations

import numpy as np


class ConcatFeatures:
    """Several feature sets side by side (for variants that add, say, the
    current grip to the face). Each part keeps its own bias."""

    def __init__(self, *parts) -> None:
        self.parts = parts
        #: Where each part's block starts.
        self.offsets = np.cumsum([0] + [p.size for p in parts[:-1]])
        self.size = int(sum(p.size for p in parts))

    def combine(self, *active: np.ndarray) -> np.ndarray:
        return np.concatenate([a + o for a, o in zip(active, self.offsets)])
