"""What waiting costs with a user (``WaitPrice``), and a face that must earn
its say (``EarnedFaceSarsa``), each on steps whose answer is known."""

import numpy as np
import pytest

from facevalue.engine.learning.agents.face_say import FaceForecast
from facevalue.engine.learning.agents.wait_price import WaitPrice


def priced(press_while_waiting: bool, trials: int = 40, wait: int = 4) -> WaitPrice:
    """Trials of: a grip, ``wait`` forced waits, a wrong trip of 2 steps pressed once."""
    price = WaitPrice(grips=8)
    for _ in range(trials):
        for _ in range(wait):
            price.see(at_station=True, pressed=False)
            price.waited()
        price.see(at_station=True, pressed=press_while_waiting)  # the tick after the last wait
        price.see(at_station=False, pressed=True)
        price.see(at_station=False, pressed=False)
        price.see(at_station=True, pressed=False)
    return price


def test_a_user_who_presses_at_waiting_makes_the_wait_unaffordable():
    patient, impatient = priced(False), priced(True)
    assert patient.hazard < 0.01 and patient.affordable >= 4
    assert impatient.hazard == pytest.approx((40 + 0.4) / (160 + 8))  # a press every fourth waited step
    assert impatient.affordable < patient.affordable and impatient.affordable <= 3


def test_before_any_evidence_the_wait_is_affordable():
    assert WaitPrice(grips=4).affordable >= 4 and WaitPrice(grips=8).affordable >= 4


def learned_say(face_tells: bool, steps: int = 3000, seed: int = 0) -> float:
    """A face coordinate that says, or does not, whether a press comes within two steps."""
    rng = np.random.default_rng(seed)
    forecast = FaceForecast(n_task_features=3, components=2)
    task_x = np.array([2])  # the task agent sees the same thing every step
    presses = rng.random(steps) < 0.2
    for t in range(steps):
        soon = presses[t + 1: t + 3].any()
        face = np.array([1.0 if (soon if face_tells else rng.random() < 0.35) else -1.0, rng.normal()])
        forecast.see(task_x, face, bool(presses[t]))
    forecast.end(False)
    return forecast.say


def test_a_face_that_forecasts_the_presses_earns_its_say_and_noise_does_not():
    assert learned_say(face_tells=True) == 1.0
    assert learned_say(face_tells=False) == 0.0
