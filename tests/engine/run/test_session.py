import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.variants import variant
from facevalue.engine.learning.agents.io import save_critic
from facevalue.engine.run.session import Session
from facevalue.engine.world.task import CleverHansEnv, CountingConfig, TaskConfig
from facevalue.engine.experiments.transfer import portable, run_transfer, train_critic
from facevalue.engine.world.populations import make_user


class ScriptedAgent:
    """Plays a fixed list of actions (an agent's interface, no learning)."""

    name = "scripted"

    def __init__(self, actions):
        from facevalue.engine.learning.agents.base import StepValues

        self.actions = list(actions)
        self.last = StepValues()

    def perceive(self, obs, landmarks, reward=0.0, info=None):
        from facevalue.engine.learning.agents import Percept

        return Percept(np.array([0]), face_present=False)

    def start(self, x, mask):
        return self.actions.pop(0)

    step = lambda self, reward, x, mask: self.actions.pop(0)  # noqa: E731

    def end(self, reward):
        pass


def test_a_press_is_the_reward_of_the_last_action_and_leaves_only_down():
    task = TaskConfig(grips=2, objects=1)
    agent = make_agent("task-sarsa", task, np.random.default_rng(0))
    session = Session(task, agent, preference=lambda obj: 1, seed=0)
    while session.env.position == 0:  # until the agent has left the station
        session.tick()
    step = session.tick(pressed=True)
    assert step.reward == -1.0 and step.pressed
    assert step.available == [task.down] and step.action_name == "down"
    assert agent.last.td_error != 0.0
    while session.env.position > 0:
        step = session.tick()
        assert step.action_name == "down"
    assert session.env.action_mask().tolist() == [1, 1, 1, 0]


def test_a_session_without_a_user_needs_the_persons_preference():
    task = TaskConfig()
    with pytest.raises(ValueError, match="preference"):
        Session(task, make_agent("task-sarsa", task, np.random.default_rng(0)))


def test_session_counts_a_wrong_trip_turned_back_before_any_press():
    task = TaskConfig(grips=2, objects=1)
    up, down = task.up, task.down
    # wrong grip out and back unpressed, then out again and pressed, then the right grip home
    script = [0, up, up, down, down, up, up, down, down, 1] + [up] * 10
    session = Session(task, ScriptedAgent(script), preference=lambda obj: 1, seed=0, episodes=1)
    for t in range(len(script)):
        session.tick(pressed=(t == 7))
    [episode] = session.history
    assert episode.wrong_trips == 2 and episode.turned_back_before_press == 1
    assert episode.presses == 1 and episode.steps == len(script)


def test_same_seed_same_session_with_a_simulated_user():
    def run():
        task = TaskConfig(grips=4, objects=None)
        agent = make_agent("face-sarsa", task, np.random.default_rng(1), variant("tuned", "face-sarsa"))
        return [(e.steps, e.presses) for e in Session(task, agent, make_user("default", 2, 0),
                                                      episodes=3, seed=5).run()]
    assert run() == run()


def test_clever_hans_passes_the_env_checker_and_a_perfect_counter_finishes():
    check_env(CleverHansEnv(CountingConfig()), skip_render_check=True)
    env = CleverHansEnv(CountingConfig(answers=5), preference=lambda obj: obj % 5, strict=True)
    for episode in range(5):
        env.reset(seed=0 if episode == 0 else None)
        number = env.preferred_grip()
        for _ in range(number):
            env.step(CountingConfig.tap)
        _, _, done, _, _ = env.step(CountingConfig.stop)
        assert done and env.steps == number + 1


def test_clever_hans_wrong_stop_and_press_start_again():
    env = CleverHansEnv(CountingConfig(answers=5), preference=lambda obj: 3, strict=True)
    env.reset(seed=0)
    env.step(CountingConfig.tap)
    _, _, done, _, _ = env.step(CountingConfig.stop)
    assert not done and env.grip == 0
    env.step(CountingConfig.tap)
    assert env.press() == -1.0 and env.grip == 0


def test_the_face_agent_runs_clever_hans_with_a_simulated_user():
    task = CountingConfig()
    config = portable(variant("tuned", "face-ac"), task, "face-ac")
    agent = make_agent("face-ac", task, np.random.default_rng(0), config)
    history = Session(task, agent, make_user("default", 1, 0), episodes=2, seed=0).run()
    assert len(history) == 2 and all(e.steps > 0 for e in history)


@pytest.mark.parametrize("agent_name", ["face-ac", "face-sarsa"])
def test_transfer_hands_the_trained_critic_to_a_fresh_agent(tmp_path, agent_name):
    config = variant("tuned", agent_name)
    rng = np.random.default_rng(0)
    weights, face_state = train_critic(agent_name, config, "default", 0, 0, 2, rng, task_seed=1)
    assert np.abs(weights).sum() > 0
    # the critic's size is the same in every task, so it loads anywhere
    for task in (TaskConfig(grips=8, objects=None), CountingConfig()):
        agent = make_agent(agent_name, task, np.random.default_rng(1), portable(config, task, agent_name))
        agent.learner.critic.set_weights(weights)
        agent.face.set_state(face_state)
        save_critic(tmp_path / "c", agent.learner, face=agent.face)
    episodes = run_transfer("transferred", CountingConfig(), config, "default", 0, 0, 2,
                            np.random.default_rng(2), train_seed=1, test_seed=2, agent_name=agent_name)
    assert len(episodes) == 2
    with pytest.raises(ValueError, match="transfer agent"):
        run_transfer("other", CountingConfig(), config, "default", 0, 0, 2, rng, 1, 2, agent_name=agent_name)

def test_the_step_limit_reaches_the_agent_as_a_truncation_in_its_last_state():
    task = TaskConfig(grips=2, objects=1, max_steps=3)
    calls = []

    class Recorder(ScriptedAgent):
        def end(self, reward):
            calls.append(("end", reward))

        def truncate(self, reward, x, mask):
            calls.append(("truncate", reward, x.tolist(), np.flatnonzero(mask).tolist()))

    up = task.up
    session = Session(task, Recorder([0, up, up]), preference=lambda obj: 1, seed=0, episodes=1)
    for _ in range(3):
        step = session.tick()
    assert step.truncated and session.history[0].truncated
    # S' is two steps up the track with grip 0: only up and down are open there
    assert calls == [("truncate", 0.0, [0], [task.up, task.down])]


@pytest.mark.parametrize("agent_name", ["face-sarsa", "task-sarsa"])
def test_no_face_is_no_face_whichever_agent_reads_it(agent_name):
    """A person's camera that sees no face: every agent's step says so alike
    (a blind study's records must not tell a task agent by its face flags)."""
    task = TaskConfig(grips=2, objects=1)
    agent = make_agent(agent_name, task, np.random.default_rng(0), variant("tuned", agent_name))
    session = Session(task, agent, None, episodes=1, preference=lambda obj: 0)
    face = make_user("clean", 0, 0).neutral
    steps = [session.tick(face=None), session.tick(face=face), session.tick(face=None)]
    assert [s.face_present for s in steps] == [False, True, False]
