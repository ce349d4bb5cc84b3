"""A face that must earn its say (``FaceForecast``, ``face_say=earned``), on
steps whose answer is known."""

import numpy as np

from facevalue.engine.learning.agents.face_say import FaceForecast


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
