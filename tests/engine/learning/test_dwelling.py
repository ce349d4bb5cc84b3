"""The tuned face agent with a user who presses at dwelling (``wait_presses``):
what it learns of this user's finger decides whether it waits for the face,
on real sessions."""

from dataclasses import replace

import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.variants import variant
from facevalue.engine.run.session import Session
from facevalue.engine.world.task import TaskConfig
from facevalue.engine.world.users.user import SimulatedUser, UserConfig

TASK = TaskConfig(grips=4, objects=None)
#: A face that tells the grip two steps late, and a finger that presses at mistakes.
CALM = UserConfig(face_delay=2, press_delay=1)
#: The same face, and a finger that presses once an agent dwelling at the
#: station has annoyed it (the ``impatient`` population's).
PRESSES_AT_DWELLING = replace(CALM, finger="annoyance", annoyance_threshold=1.2, dwell_annoyance=0.45,
                              annoyance_memory=0.9, station_patience=10**6)


def _session(user: UserConfig, seed: int, episodes: int):
    agent = make_agent("face-sarsa", TASK, np.random.default_rng(seed), variant("tuned", "face-sarsa"))
    session = Session(TASK, agent, SimulatedUser(user, seed), episodes=episodes, seed=seed)
    steps = station = 0
    waits = []  # the wait after each episode
    while not session.finished:
        before = len(session.history)
        station += session.tick().position == 0
        steps += 1
        if len(session.history) > before:
            waits.append(agent.evidence.wait)
    return agent, station / steps, waits


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_agent_dwells_less_with_a_user_who_presses_at_dwelling(seed):
    calm, calm_share, _ = _session(CALM, seed, episodes=8)
    impatient, impatient_share, waits = _session(PRESSES_AT_DWELLING, seed, episodes=8)
    # the same face tells both users' grips: only the finger differs
    assert calm.evidence.wait > 0
    limit = variant("tuned", "face-sarsa").wait_presses
    assert impatient.evidence.press_rate > limit > calm.evidence.press_rate
    assert impatient.evidence.wait == 0 and waits.index(0) <= 2  # within three episodes
    assert impatient_share < calm_share


def test_a_saved_agent_keeps_what_it_learned_of_the_finger(tmp_path):
    from facevalue.engine.learning.agents.io import load_agent, save_agent

    agent, _, _ = _session(PRESSES_AT_DWELLING, 0, episodes=3)
    assert agent.evidence.waited > 0 and agent.evidence.wait == 0
    path = save_agent(tmp_path / "agent", agent.learner, face=agent.face, evidence=agent.evidence)
    loaded = make_agent("face-sarsa", TASK, np.random.default_rng(1), variant("tuned", "face-sarsa"))
    load_agent(path, loaded.learner, loaded.face, loaded.evidence)
    assert (loaded.evidence.waited, loaded.evidence.waited_presses) == (agent.evidence.waited,
                                                                      agent.evidence.waited_presses)
    assert loaded.evidence.wait == 0
    # a file saved before the finger was counted: none counted yet
    older = {key: value for key, value in agent.evidence.state().items() if key != "waited"}
    loaded.evidence.set_state(older)
    assert loaded.evidence.waited == 0 and loaded.evidence.press_rate == pytest.approx(0.1)


def test_face_since_reads_the_face_apart_by_the_steps_since_the_grip_changed():
    from facevalue.engine.world.users.face import head_pose

    landmarks = head_pose(SimulatedUser(CALM, 0).neutral, np.array([320.0, 240.0]), 60.0, 0.0)
    since = variant("tuned", "face-sarsa").face_since
    seen = {}
    for position, steps in [(0, 0), (0, 1), (0, since), (0, since + 4), (3, 0), (3, 2)]:
        agent = make_agent("face-sarsa", TASK, np.random.default_rng(0), variant("tuned", "face-sarsa"))
        face = agent.perception.parts[0]
        agent.memory.see(0, 0.0)
        for _ in range(steps):
            agent.memory.see(0, 0.0)
        seen[position, steps] = face(np.array([0, 0, position, 0]), landmarks, None, agent.memory)
    block = face.features.size
    assert face.size == (since + 2) * block
    assert {key: set(x // block) for key, x in seen.items()} == {
        (0, 0): {0}, (0, 1): {1}, (0, since): {since}, (0, since + 4): {since}, (3, 0): {since + 1}, (3, 2): {since + 1}}
    # the same face, in each block the same features
    assert len({tuple(x % block) for x in seen.values()}) == 1
