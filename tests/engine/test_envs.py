"""The registered envs work with Gymnasium's own checker, wrappers and vector envs."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.wrappers import FlattenObservation, RecordEpisodeStatistics

import facevalue.engine.envs  # noqa: F401  (registers the ids)
from facevalue.engine.envs import ENVS

#: Short episodes, so that a random policy finishes some in a few hundred steps.
SHORT = {
    "facevalue/GripSelection-v0": {"max_steps": 20},
    "facevalue/CleverHans-v0": {"max_steps": 20},
    "facevalue/FaceValuing-v0": {"max_steps": 20},
}


def random_steps(env, n: int, seed: int = 0) -> list[dict]:
    """``n`` steps of uniformly random actions, masked ones too; the infos of the episodes' ends."""
    env.action_space.seed(seed)
    env.reset(seed=seed)
    ends = []
    for _ in range(n):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            ends.append(info)
            env.reset()
    return ends


def test_every_id_is_registered_on_import_of_the_engine():
    assert set(ENVS) == {"facevalue/GripSelection-v0", "facevalue/CleverHans-v0", "facevalue/FaceValuing-v0"}
    assert set(ENVS) <= set(gym.registry)


@pytest.mark.parametrize("env_id", list(ENVS))
def test_passes_the_env_checker_render_included(env_id):
    env = gym.make(env_id, render_mode="ansi")
    check_env(env.unwrapped)
    assert env.metadata["render_fps"] > 0 and "ansi" in env.metadata["render_modes"]
    env.reset(seed=0)
    assert isinstance(env.render(), str) and env.render()


@pytest.mark.parametrize("env_id", list(ENVS))
def test_record_episode_statistics_counts_episodes_without_a_key_collision(env_id):
    env = RecordEpisodeStatistics(gym.make(env_id, **SHORT[env_id]))
    ends = random_steps(env, 200)
    assert ends and all(info["episode"]["l"] > 0 for info in ends)
    assert all("episode_index" in info for info in ends)


@pytest.mark.parametrize("env_id", list(ENVS))
def test_flatten_observation_gives_a_bounded_box(env_id):
    env = FlattenObservation(gym.make(env_id, **SHORT[env_id]))
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box) and np.isfinite(space.high).all()
    assert space.shape[0] < 2000  # one-hot objects: bounded, and small
    random_steps(env, 50)


@pytest.mark.parametrize("vector", [gym.vector.SyncVectorEnv, gym.vector.AsyncVectorEnv])
@pytest.mark.parametrize("env_id", list(ENVS))
def test_four_copies_in_a_vector_env(env_id, vector):
    envs = vector([lambda: gym.make(env_id, **SHORT[env_id]) for _ in range(4)])
    try:
        obs, info = envs.reset(seed=0)
        envs.action_space.seed(0)
        for _ in range(30):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
            assert envs.observation_space.contains(obs) and reward.shape == (4,)
        assert info["action_mask"].shape[0] == 4
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", list(ENVS))
def test_every_draw_follows_the_reset_seed(env_id):
    def run(seed):
        env = gym.make(env_id, **SHORT[env_id])
        env.action_space.seed(1)
        observations = [env.reset(seed=seed)[0]]
        for _ in range(60):
            obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
            observations.append(obs)
            if terminated or truncated:
                observations.append(env.reset()[0])
        return observations

    def equal(a, b):
        return len(a) == len(b) and all(data_equivalence(x, y) for x, y in zip(a, b))

    assert equal(run(7), run(7))
    assert not equal(run(7), run(8))


@pytest.mark.filterwarnings("ignore:.*render_mode='human'")
def test_an_unknown_render_mode_is_refused_naming_it():
    for env_id in ENVS:
        with pytest.raises(ValueError, match="unknown render_mode 'human': expected one of ansi"):
            gym.make(env_id, render_mode="human")


@pytest.mark.parametrize("env_id", list(ENVS))
def test_pickles_at_any_point_and_the_copy_goes_on_as_the_original(env_id):
    env = gym.make(env_id, **SHORT[env_id])
    fresh = pickle.loads(pickle.dumps(env))  # before reset
    env.action_space.seed(0)
    steps, copies = [("reset", env.reset(seed=3))], {}
    while len(steps) < 60:  # copies after the reset, mid-episode, and after an episode's end and the next reset
        if len(steps) in (1, 9) or (len(copies) < 3 and steps[-1][0] == "reset" and len(steps) > 9):
            copies[len(steps)] = pickle.loads(pickle.dumps(env))
        action = env.action_space.sample()
        out = env.step(action)
        steps.append((action, out))
        if out[2] or out[3]:
            steps.append(("reset", env.reset()))
    assert len(copies) == 3  # an episode ended after the mid-episode copy
    fresh.reset(seed=3)
    copies[1] = fresh
    for start, copy in copies.items():
        for action, expected in steps[start:]:
            got = copy.reset() if action == "reset" else copy.step(action)
            assert data_equivalence(got, expected), (start, action)
