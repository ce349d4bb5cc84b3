"""The face actor-critic of ``tuned``: an actor that never sees the face
(``actor_input="task"``), so the face enters through the critic's TD error,
and a face that has to earn its say there (``face_say="told"``,
``EarnedFaceActorCritic``): with no say, the actor learns from a task-only
critic's TD error and the agent is task-ac."""

import dataclasses

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.agents.actor_critic import (ActorCriticAgent, ActorCriticConfig,
                                                           EarnedFaceActorCritic)
from facevalue.engine.learning.agents.io import load_agent, save_agent
from facevalue.engine.learning.variants import variant
from facevalue.engine.world.task import TaskConfig

CONFIG = ActorCriticConfig(actor_input="task", alpha_pi=0.3, traces="replacing")
FACE, TASK, ACTIONS = 6, 5, 3


class Judge:
    def __init__(self, say: float) -> None:
        self.say = say


def _steps(seed: int, n: int = 200):
    """Active features: one face feature (< FACE) and two of the rest, and a reward."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = np.sort(np.concatenate([[rng.integers(FACE)], FACE + rng.choice(TASK, 2, replace=False)]))
        yield x, -float(rng.random() < 0.3)


def _drive(agent, seed: int, view=lambda x: x):
    mask = np.ones(ACTIONS, dtype=np.int8)
    steps = list(_steps(seed))
    actions = [agent.start(view(steps[0][0]), mask)]
    for i, (x, reward) in enumerate(steps[1:], 1):
        if i % 50 == 0:
            agent.end(reward)
            actions.append(agent.start(view(x), mask))
        else:
            actions.append(agent.step(reward, view(x), mask))
    return actions


def test_an_actor_on_the_task_features_never_sees_the_face():
    agent = ActorCriticAgent(FACE + TASK, ACTIONS, CONFIG, np.random.default_rng(0), face_size=FACE)
    assert agent.theta.shape == (ACTIONS, TASK)
    mask = np.ones(ACTIONS, dtype=np.int8)
    _, p, psi = agent.policy(0.0, mask, np.array([2, FACE + 1, FACE + 3]))
    assert psi.tolist() == [1, 3]
    _drive(agent, 1)
    # two states that differ only in the face get the same policy
    _, p_a, _ = agent.policy(0.0, mask, np.array([0, FACE + 1, FACE + 3]))
    _, p_b, _ = agent.policy(0.0, mask, np.array([5, FACE + 1, FACE + 3]))
    np.testing.assert_array_equal(p_a, p_b)
    assert not np.allclose(p_a, 1 / ACTIONS)  # and it has learned


def test_a_face_without_its_say_learns_as_the_task_actor_critic_does():
    earned = EarnedFaceActorCritic(FACE + TASK, ACTIONS, FACE, Judge(0.0), CONFIG, np.random.default_rng(3))
    task = ActorCriticAgent(TASK, ACTIONS, CONFIG, np.random.default_rng(3))
    actions = _drive(earned, 2)
    assert actions == _drive(task, 2, view=lambda x: x[x >= FACE] - FACE)
    np.testing.assert_allclose(earned.theta, task.theta)
    np.testing.assert_allclose(earned.task_critic.weights, task.critic.weights)
    # its own critic, over the face too, has learned beside it
    assert np.abs(earned.critic.weights[:FACE]).sum() > 0


def test_a_face_with_its_say_learns_as_the_face_actor_critic_does():
    earned = EarnedFaceActorCritic(FACE + TASK, ACTIONS, FACE, Judge(1.0), CONFIG, np.random.default_rng(4))
    face = ActorCriticAgent(FACE + TASK, ACTIONS, CONFIG, np.random.default_rng(4), face_size=FACE)
    assert _drive(earned, 5) == _drive(face, 5)
    np.testing.assert_allclose(earned.theta, face.theta)
    np.testing.assert_allclose(earned.critic.weights, face.critic.weights)


def test_shared_blame_has_the_actor_follow_the_mean_of_both_critics():
    """blame="shared" (tuned's face-ac): with its say, the actor's step is
    the mean of its full critic's and its task-only critic's TD errors."""
    agent = EarnedFaceActorCritic(FACE + TASK, ACTIONS, FACE, Judge(1.0), dataclasses.replace(CONFIG, blame="shared"),
                                  np.random.default_rng(6))
    _drive(agent, 8)  # the two critics have learned, apart
    mask = np.ones(ACTIONS, dtype=np.int8)
    (x0, _), (x1, reward) = list(_steps(9, 2))
    agent.start(x0, mask)
    agent.step(0.0, x0, mask)
    task_view = agent.task_critic.positions
    delta_task = reward + agent.task_critic.value(task_view(x1[x1 >= FACE] - FACE)) \
        - agent.task_critic.value(task_view(x0[x0 >= FACE] - FACE))
    theta = agent.theta.copy()
    agent.step(reward, x1, mask)
    delta_full = agent.last.td_error
    assert abs(delta_full - delta_task) > 1e-3  # the critics disagree: the mean is neither
    # 2 task features active: the actor's step size is alpha_pi over 2
    expected = theta + CONFIG.alpha_pi / 2 * 0.5 * (delta_full + delta_task) * agent.theta_trace
    np.testing.assert_allclose(agent.theta, expected)


def test_tuned_face_ac_earns_its_say_and_keeps_its_task_critic_in_its_file(tmp_path):
    task = TaskConfig(grips=4, objects=None)
    config = variant("tuned", "face-ac")
    assert (config.face_say, config.actor_critic.actor_input) == ("told", "task")
    agent = make_agent("face-ac", task, np.random.default_rng(0), config)
    assert isinstance(agent.learner, EarnedFaceActorCritic) and agent.learner.judge is agent.evidence
    assert not isinstance(make_agent("task-ac", task, np.random.default_rng(0), variant("tuned", "task-ac")).learner,
                          EarnedFaceActorCritic)
    rng = np.random.default_rng(1)
    agent.learner.task_critic.set_weights(rng.normal(size=agent.learner.task_critic.weights.shape))
    path = save_agent(tmp_path / "a.npz", agent.learner, face=agent.face, evidence=agent.evidence)
    fresh = make_agent("face-ac", task, np.random.default_rng(0), config)
    load_agent(path, fresh.learner, face=fresh.face, evidence=fresh.evidence)
    np.testing.assert_array_equal(fresh.learner.task_critic.weights, agent.learner.task_critic.weights)
    # a face-ac saved before it had one is refused, naming what is missing
    plain = ActorCriticAgent(agent.learner.n_features, agent.learner.n_actions, config.actor_critic,
                             face_size=agent.learner._face_size)
    old = save_agent(tmp_path / "old.npz", plain)
    with pytest.raises(ValueError, match="holds no task-only critic"):
        load_agent(old, fresh.learner)


def test_a_say_earned_by_forecasting_is_refused_for_the_actor_critic():
    """face_say=earned is Sarsa's: the actor-critic used to be built without
    it, silently (the plain face actor-critic)."""
    config = dataclasses.replace(variant("tuned", "face-ac"), face_say="earned")
    with pytest.raises(ValueError, match="face-ac: face_say=earned .* is Sarsa's"):
        make_agent("face-ac", TaskConfig(grips=4, objects=None), np.random.default_rng(0), config)
