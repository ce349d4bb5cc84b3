"""The wait that a press ends (``wait_ends_on_press``), and the per-user
finger lag that decides which presses count, on real sessions."""

from dataclasses import replace

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.agents.actions import WaitForFace
from facevalue.engine.learning.agents.perception import GripMemory
from facevalue.engine.learning.variants import variant
from facevalue.engine.run.session import Session
from facevalue.engine.world.task import TaskConfig
from facevalue.engine.world.users.user import SimulatedUser, UserConfig

TASK = TaskConfig(grips=4, objects=None)


def _agent_after(user: UserConfig, seed: int, episodes: int = 6):
    config = replace(variant("tuned", "face-sarsa"), wait_ends_on_press=True)
    agent = make_agent("face-sarsa", TASK, np.random.default_rng(seed), config)
    Session(TASK, agent, SimulatedUser(user, seed), episodes=episodes, seed=seed).run()
    return agent


@pytest.mark.parametrize("seed", [0, 1])
def test_the_finger_lag_follows_the_users_press_delay(seed):
    sure = dict(press_chance=1.0, vigilance_drift=0.0)
    quick = _agent_after(UserConfig(face_delay=0, press_delay=0, **sure), seed).memory
    slow = _agent_after(UserConfig(face_delay=3, press_delay=3, **sure), seed).memory
    assert len(quick.trip_press_lags) >= 10 and len(slow.trip_press_lags) >= 10
    assert quick.finger_lag == 0 and slow.finger_lag == 3


def _memory(lags, grip=1):
    memory = GripMemory()
    memory.trip_press_lags = list(lags)
    memory.see(grip, 0.0)  # a new episode: the grip has just been taken
    return memory


def _waits(wait: WaitForFace) -> bool:
    return wait.mask(np.ones(6, dtype=np.int8)).sum() == 1


def test_a_press_ends_the_wait_only_when_this_users_finger_gave_it_for_the_grip_held():
    memory = _memory([2, 2, 3])
    wait = WaitForFace(4, memory, ends_on_press=True)
    assert _waits(wait)
    memory.see(1, -1.0)  # a step after the change: for this finger, a press for the grip before
    assert memory.pressed_at == 1 and _waits(wait)
    memory = _memory([2, 2, 3])
    wait = WaitForFace(4, memory, ends_on_press=True)
    memory.see(1, 0.0)
    memory.see(1, -1.0)  # two steps after: for the grip held, or for the waiting
    assert memory.pressed_at == 2 and not _waits(wait)
    # the same press, with no finger lag known yet or without the option, does not end it
    memory.trip_press_lags = []
    assert _waits(wait)
    memory.trip_press_lags = [2]
    assert _waits(WaitForFace(4, memory))


def test_a_trip_counts_its_first_press_only_and_the_station_starts_a_new_one():
    memory = GripMemory()
    memory.see(0, 0.0, at_station=True)
    for reward in (0.0, 0.0, -1.0, -1.0):  # away from the station: pressed on its third step
        memory.see(0, reward, at_station=False)
    memory.see(0, 0.0, at_station=True)
    memory.see(0, -1.0, at_station=False)  # the next trip: pressed on its first
    assert memory.trip_press_lags == [2, 0] and memory.finger_lag == 1
