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


class _Judge:
    def __init__(self, say: float) -> None:
        self.say = say


def _explored(say: float, task_epsilon: float | None) -> float:
    """The share of 2000 choices that were not the learners' greedy action."""
    from facevalue.engine.learning.agents.sarsa import EarnedFaceSarsa, SarsaConfig

    learner = EarnedFaceSarsa(6, 4, 2, _Judge(say), SarsaConfig(epsilon=0.5), rng=np.random.default_rng(3),
                              task_epsilon=task_epsilon)
    x, mask = np.array([0, 3]), np.ones(4, dtype=bool)
    for table in (learner.w, learner.task_view):
        w = table.weights
        w[:, 2] = 1.0  # action 2 the best in both learners
        table.set_weights(w)
    return float(np.mean([learner._choose(x, mask)[0] != 2 for _ in range(2000)]))


def test_without_a_say_the_agent_explores_as_the_task_agent():
    """``say_epsilon``: with no say, the task agent's rate; with one, the face agent's."""
    assert _explored(0.0, 0.0) == 0.0
    assert abs(_explored(1.0, 0.0) - 0.5 * 3 / 4) < 0.05  # a random action is the greedy one a quarter of the time
    assert abs(_explored(0.0, None) - 0.5 * 3 / 4) < 0.05  # none given: its own rate
