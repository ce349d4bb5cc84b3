"""The waiting rule's mask (``WaitForFace``): only the held grip while it waits."""

import numpy as np
import pytest

from facevalue.engine.learning.agents.actions import WaitForFace
from facevalue.engine.learning.agents.perception import GripMemory


def _masks(until_press: bool, presses: set[int], steps: int = 6) -> list[bool]:
    """Whether each step after a change to grip 2 was a forced wait, a press on the ticks in ``presses``."""
    memory = GripMemory()
    wait = WaitForFace(4, memory, until_press=until_press)
    full = np.ones(7, dtype=np.int8)
    forced = []
    for tick in range(steps):
        memory.see(2, -1.0 if tick in presses else 0.0)
        mask = wait.mask(full)
        forced.append(bool(mask.sum() == 1 and mask[2] == 1))
    return forced


@pytest.mark.parametrize("until_press", [False, True])
def test_without_a_press_the_wait_is_waited_out(until_press):
    assert _masks(until_press, set()) == [True] * 4 + [False] * 2


def test_a_press_ends_the_wait_only_with_until_press():
    assert _masks(False, {1}) == [True] * 4 + [False] * 2
    assert _masks(True, {1}) == [True, False, False, False, False, False]


def test_a_new_grip_is_waited_for_again_after_a_press():
    memory = GripMemory()
    wait = WaitForFace(3, memory, until_press=True)
    full = np.ones(7, dtype=np.int8)
    memory.see(1, -1.0)
    assert wait.mask(full).sum() == 7  # pressed at once: free
    memory.see(2, 0.0)  # a change: the press was the last grip's
    assert list(wait.mask(full)) == [0, 0, 1, 0, 0, 0, 0]
