import pickle

import gymnasium as gym

import facevalue.engine.envs  # noqa: F401  (registers the ids)
import numpy as np
import pytest

from facevalue.engine.learning.agents import make_agent
from facevalue.engine.learning.variants import variant
from facevalue.engine.run.face_valuing import FaceValuingEnv
from facevalue.engine.run.session import Session
from facevalue.engine.world.task import TaskConfig
from facevalue.engine.world.populations import make_user
from tests.engine.env_client import episode_ends_through_the_env
from tests.engine.face_fixtures import bundle  # noqa: F401 - fixture


def episodes_through_the_env(agent, env, n: int, seed: int) -> list[tuple]:
    """The project's own agent as a Gymnasium client: each episode's counts."""
    return [(info["steps"], info["presses"], info["wrong_trips"], info["turned_back_before_press"])
            for info, _ in episode_ends_through_the_env(agent, env, n, seed)]


@pytest.mark.parametrize("name", ["task-sarsa", "face-sarsa"])
def test_an_agent_through_the_env_has_the_pilots_episodes_exactly(name):
    # the same user, task seed and agent seed: the env is the step loop, not a copy of it
    task = TaskConfig(grips=4, objects=None)

    def agent():
        return make_agent(name, task, np.random.default_rng(1), variant("tuned", name))

    session = Session(task, agent(), make_user("default", 2, 0), episodes=3, seed=5)
    expected = [(e.steps, e.presses, e.wrong_trips, e.turned_back_before_press) for e in session.run()]
    # object_encoding="index": the task's own [object, grip, position, locked], what the agents read
    env = FaceValuingEnv(population="default", user=2, user_seed=0, grips=4, objects=None, object_encoding="index")
    assert episodes_through_the_env(agent(), env, 3, seed=5) == expected


def test_the_reward_is_the_press_and_it_locks_the_agent_until_the_station():
    env = FaceValuingEnv(user=0, user_seed=0, grips=4)
    obs, info = env.reset(seed=0)
    wrong = (env.session.env.preferred_grip() + 1) % 4
    obs, reward, *_, info = env.step(wrong)
    rewards = [reward]
    while rewards[-1] == 0.0:  # up the track with the wrong grip, until the user presses
        obs, reward, terminated, truncated, info = env.step(env.task.up)
        rewards.append(reward)
        assert not (terminated or truncated)
    assert rewards[-1] == -1.0 and info["pressed"] and info["presses"] >= 1
    assert obs["task"][2] == 1 and info["action_mask"].tolist() == [0, 0, 0, 0, 0, 1]  # [grip, position, locked]
    assert env.action_masks().tolist() == [False] * 5 + [True]
    assert obs["no_face"] == 0 and obs["landmarks"].shape == (136,) and env.observation_space.contains(obs)


def test_a_seeded_reset_starts_a_new_session_and_an_unseeded_one_the_next_episode():
    env = FaceValuingEnv(user=0, user_seed=0, max_steps=5)
    env.reset(seed=3)
    first = env.session
    for _ in range(5):
        env.step(env.task.up)
    env.reset()
    assert env.session is first and env.unwrapped.session.env.episode == 1
    env.reset(seed=3)
    assert env.session is not first and env.session.env.episode == 0
    env.reset(options={"user": 4})
    assert env.session.user.name == "default-4"


def test_without_a_user_seed_the_user_follows_the_reset_seed():
    def face(seed):
        return FaceValuingEnv(user=0).reset(seed=seed)[0]["landmarks"]

    assert np.array_equal(face(1), face(1)) and not np.array_equal(face(1), face(2))


def test_made_by_id_with_its_options():
    env = gym.make("facevalue/FaceValuing-v0", population="slow", user=3, grips=8, objects=2)
    obs, info = env.reset(seed=0)
    assert env.action_space.n == 10 and env.observation_space["task"].nvec.tolist() == [8, 11, 2]
    assert env.observation_space["object"].shape == (2,)  # two objects: one-hot
    assert env.unwrapped.session.user.name == "slow-3"


@pytest.mark.parametrize("kwargs, message", [
    ({"sensor": "webcam"}, "unknown sensor 'webcam': expected one of landmarks, tracker, tracker-model"),
    ({"population": "grumpy"}, "unknown population 'grumpy': expected one of default, clean"),
    ({"user": -1}, "user -1: expected a user index"),
    ({"user_seed": "x"}, "user_seed 'x': expected an integer"),
    ({"grips": 0}, "grips must be at least 1, got 0"),
])
def test_bad_options_are_refused_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FaceValuingEnv(**kwargs)


def test_bad_reset_options_and_actions_are_refused_naming_them():
    env = FaceValuingEnv()
    with pytest.raises(ValueError, match="unknown reset option 'grips': expected population, user, user_seed"):
        env.reset(options={"grips": 2})
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="unknown action 9: expected 0..5"):
        env.step(9)
    short = FaceValuingEnv(max_steps=1)
    short.reset(seed=0)
    assert short.step(short.task.up)[3]  # truncated at once
    with pytest.raises(RuntimeError, match="after the episode ended: call reset"):
        short.step(short.task.up)


@pytest.mark.parametrize("sensor", ["tracker", "tracker-model"])
def test_the_env_sees_the_users_face_through_its_sensor(sensor, bundle):  # noqa: F811
    from facevalue.engine.landmarks import interocular
    from facevalue.engine.world.users.face import head_pose

    env = FaceValuingEnv(user=1, user_seed=0, sensor=sensor)
    env.reset(seed=2)
    for _ in range(4):
        obs = env.step(env.task.up)[0]
        assert obs["no_face"] == 0 and env.observation_space.contains(obs)
        user, camera = env.session.user, env.session.camera
        p = user.pose
        if sensor == "tracker":  # where the rendered face's points are
            truth = camera.renderer.points(p.face, p.centre, p.scale, p.roll)
        else:  # the user's face without its landmark noise
            truth = head_pose(p.face, p.centre, user.config.face_px * p.scale, p.roll)
        # the same face, read another way: near, never the same points
        error = np.linalg.norm(obs["landmarks"].reshape(68, 2) - truth, axis=1).mean() / interocular(truth)
        assert 0 < error < 0.08
    if sensor == "tracker":  # MediaPipe's landmarker follows the face: it cannot be copied, and says so
        with pytest.raises(TypeError, match="sensor='tracker' does not pickle"):
            pickle.dumps(env)
    env.close()
    assert env._landmarker is None
