"""Do no harm with a face that says nothing (``tuned``'s ``face_say=told``): the face
agent falls back to its task-only learner, and stops waiting, once its
evidence has seen the face tell the grip at no step; with the values of the
steps its wait held carried over (``wait_carry``). On real sessions."""

from dataclasses import replace

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.agents.actions import WaitForFace
from facevalue.engine.learning.variants import variant
from facevalue.engine.run.session import Session
from facevalue.engine.world.task import TaskConfig
from facevalue.engine.world.users.face import head_pose
from facevalue.engine.world.users.user import SimulatedUser, UserConfig

TASK = TaskConfig(grips=4, objects=None)
#: A face that tells the grip two steps late.
TELLS = UserConfig(face_delay=2, press_delay=1)
#: The same user with no expression at all: only the webcam's noise and the head's motion.
BLANK = replace(TELLS, amplitude=0.0, landmark_noise_px=1.0, head_shift_px=2.0)
#: Episodes within which the fallback decides (``FaceEvidence.MIN_EPISODES`` is 2).
DECIDES_WITHIN = 4


def _config():
    config = variant("tuned", "face-sarsa")
    assert (config.face_say, config.wait_carry) == ("told", True)
    return config


def _session(user: UserConfig, seed: int, episodes: int):
    agent = make_agent("face-sarsa", TASK, np.random.default_rng(seed), _config())
    session = Session(TASK, agent, SimulatedUser(user, seed), episodes=episodes, seed=seed)
    says = []  # the face's say after each episode
    while not session.finished:
        before = len(session.history)
        session.tick()
        if len(session.history) > before:
            says.append(agent.learner.say)
    return agent, says


def _wait(agent) -> int:
    return next(w.wait for w in agent.actions if isinstance(w, WaitForFace))


def test_a_blank_face_loses_its_say_and_the_wait_within_four_episodes():
    # measured: 9 of these 12 blank users within 4 episodes (seeds 0, 6 and 9
    # not), and 8 still without it after the 4th (seed 2 got it back): by
    # chance the noise of a blank face can beat the base rate by the margin
    # at some step, and then it keeps, or gets back, its say
    decided = without = 0
    for seed in range(12):
        blank, says = _session(BLANK, seed, episodes=DECIDES_WITHIN)
        decided += 0.0 in says
        if says[-1] == 0.0:
            without += 1
            assert _wait(blank) == 0
    assert decided >= 9 and without >= 8
    # then it acts on its task-only learner: the face's values have no part in its choice
    assert says[-1] == 0.0  # seed 11's
    landmarks = head_pose(SimulatedUser(BLANK, 11).neutral, np.array([320.0, 240.0]), 60.0, 0.0)
    x = blank.perception(np.array([0, 0, 0, 0]), landmarks, None, blank.memory).x
    action, value = blank.learner._choose(x, np.ones(TASK.n_actions))
    assert not np.allclose(blank.learner._q_full, blank.learner._q_task)
    assert value == blank.learner._q_task[action]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_face_that_tells_keeps_its_say_and_its_wait(seed):
    told, says = _session(TELLS, seed, episodes=6)
    assert says == [1.0] * 6 and _wait(told) > 0


def test_a_shorter_wait_carries_the_first_free_steps_values_to_the_steps_it_frees():
    agent = make_agent("face-sarsa", TASK, np.random.default_rng(0), _config())
    evidence, learner, perception = agent.evidence, agent.learner, agent.perception
    rng = np.random.default_rng(1)
    before = {name: rng.normal(size=table.weights.shape) for name, table in
              (("w", learner.w), ("task_view", learner.task_view))}
    learner.w.set_weights(before["w"])
    learner.task_view.set_weights(before["task_view"])
    wait = evidence.free_from
    assert wait == _wait(agent) == 4
    evidence.waited, evidence.waited_presses = 20, 20  # this user presses at every waited step
    assert _wait(agent) == 0
    agent._carry_wait()
    assert evidence.free_from == 0
    source = perception.station_rows(wait)
    for name, table in (("w", learner.w), ("task_view", learner.task_view)):
        after = table.weights
        changed = set(np.flatnonzero((after != before[name]).any(axis=1)))
        expected = set()
        for since in range(wait):
            for free, freed in zip(source, perception.station_rows(since)):
                if free is None or np.array_equal(free, freed):
                    continue
                np.testing.assert_array_equal(after[freed, 1:], before[name][free, 1:])
                np.testing.assert_array_equal(after[freed, 0], before[name][freed, 0])  # keep: its own
                expected |= set(freed.tolist())
        assert changed == expected and expected
    # nothing more to carry once free from the first step
    weights = learner.w.weights
    agent._carry_wait()
    np.testing.assert_array_equal(learner.w.weights, weights)


def test_a_saved_agent_keeps_its_task_only_learner_and_its_recent_evidence(tmp_path):
    from facevalue.engine.learning.agents.io import load_agent, save_agent

    agent, says = _session(BLANK, 3, episodes=4)
    assert says[-1] == 0.0
    path = save_agent(tmp_path / "agent", agent.learner, face=agent.face, evidence=agent.evidence)
    loaded = make_agent("face-sarsa", TASK, np.random.default_rng(1), _config())
    load_agent(path, loaded.learner, loaded.face, loaded.evidence)
    np.testing.assert_array_equal(loaded.learner.task_view.weights, agent.learner.task_view.weights)
    np.testing.assert_array_equal(loaded.evidence.recent, agent.evidence.recent)
    assert loaded.evidence.free_from == agent.evidence.free_from
    assert loaded.learner.say == agent.learner.say == 0.0
    # a file saved before the recent losses and the carry were kept: every episode counted, nothing to carry
    older = {key: value for key, value in agent.evidence.state().items() if key not in ("recent", "free_from")}
    loaded.evidence.set_state(older)
    np.testing.assert_array_equal(loaded.evidence.recent, [agent.evidence.loss, agent.evidence.base_loss,
                                                           agent.evidence.trials])
    assert loaded.evidence.free_from == loaded.evidence.wait
