"""Who gets which condition when: codes for the conditions and an order of
them for each participant, all drawn from one secret seed.

The seed comes from the operating system's entropy (``secrets``), never from
anything a researcher typed, and is kept in the study folder's
``allocation.json`` (0600) with the codes' meaning: the one file that can
unblind the study.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass

import numpy as np

from .config import CODES, Condition, StudyConfig

ALLOCATION_FORMAT = "facevalue-allocation/1"


def latin_square(k: int) -> list[list[int]]:
    """Orders of ``k`` conditions in which each condition comes at each
    position equally often and follows each other condition equally often
    (Williams' design): ``k`` rows for even ``k``, ``2k`` (the ``k`` and
    their mirror images) for odd ``k``. Two conditions: AB and BA."""
    first, low, high = [0], 1, k - 1
    while len(first) < k:  # 0, 1, k-1, 2, k-2, ...
        first.append(low)
        low += 1
        if len(first) < k:
            first.append(high)
            high -= 1
    rows = [[(c + i) % k for c in first] for i in range(k)]
    return rows if k % 2 == 0 else rows + [row[::-1] for row in rows]


@dataclass(frozen=True)
class Allocation:
    """``seed``: the secret; ``codes``: code → index into the config's conditions."""

    seed: int
    codes: dict[str, int]

    @classmethod
    def draw(cls, config: StudyConfig) -> Allocation:
        seed = secrets.randbits(128)
        k = len(config.conditions)
        # which code is which condition: not the config's order, or the config would unblind it
        shuffled = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,))).permutation(k)
        return cls(seed, {CODES[i]: int(shuffled[i]) for i in range(k)})

    def condition(self, config: StudyConfig, code: str) -> Condition:
        return config.conditions[self.codes[code]]

    def order(self, config: StudyConfig, slot: int) -> list[str]:
        """The codes in the order participant number ``slot`` (0, 1, …, in the
        order they first came) works with them. ``balanced``: the Latin
        square's rows, each block of as many participants as rows taking
        every row once in a shuffled order; ``random``: a permutation each."""
        codes = sorted(self.codes)
        k = len(codes)
        if config.order == "random":
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(1, slot)))
            return [codes[i] for i in rng.permutation(k)]
        rows = latin_square(k)
        block, place = divmod(slot, len(rows))
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(2, block)))
        return [codes[i] for i in rows[int(rng.permutation(len(rows))[place])]]

    def session_seed(self, slot: int) -> int:
        """The seed of participant ``slot``'s sessions (the same in each, so a
        simulated participant is one user across them, and the task's draws too)."""
        return int(np.random.SeedSequence(self.seed, spawn_key=(3, slot)).generate_state(1)[0])

    def secret(self) -> bytes:
        """The seed as bytes: the key a study's sealed files are derived from."""
        return self.seed.to_bytes(16, "big")

    def to_json(self) -> dict:
        return {"format": ALLOCATION_FORMAT, "seed": f"{self.seed:032x}", "codes": self.codes}

    @classmethod
    def from_json(cls, data: dict) -> Allocation:
        if data.get("format") != ALLOCATION_FORMAT:
            raise ValueError(f"expected {ALLOCATION_FORMAT}, got {data.get('format')!r}")
        return cls(int(data["seed"], 16), {str(k): int(v) for k, v in data["codes"].items()})
