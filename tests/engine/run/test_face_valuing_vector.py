"""FaceValuing-v0's native vector env is N FaceValuing-v0 envs: what
SyncVectorEnv over gymnasium.make gives, step for step."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import facevalue.engine.envs  # noqa: F401  (registers the ids)
from facevalue.engine.run.face_valuing_vector import FaceValuingVectorEnv

ID = "facevalue/FaceValuing-v0"


def rollout(envs, steps: int, seed: int = 0, reset_seed=7) -> list:
    """Random actions, masked ones too, through episode ends and autoresets."""
    envs.action_space.seed(seed)
    out = [envs.reset(seed=reset_seed)]
    for _ in range(steps):
        out.append(envs.step(envs.action_space.sample()))
    return out


@pytest.mark.parametrize("kwargs", [
    {"max_steps": 12},  # the env's own step limit
    {"max_steps": 30, "max_episode_steps": 9, "objects": 3, "mask_in_obs": True},  # TimeLimit's, before the env's
    {"user": [0, 3, 5], "user_seed": 2, "population": "slow", "object_encoding": "index", "max_steps": 15},
])
def test_the_native_vector_env_steps_as_sync_vector_env_over_make(kwargs):
    users = kwargs.pop("user", [1, 1, 1])
    sync = gym.vector.SyncVectorEnv([lambda u=u: gym.make(ID, user=u, **kwargs) for u in users])
    native = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", user=users, **kwargs)
    assert isinstance(native.unwrapped, FaceValuingVectorEnv)
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert native.observation_space == sync.observation_space and native.action_space == sync.action_space
    expected, got = rollout(sync, 60), rollout(native, 60)
    assert any(step[2].any() or step[3].any() for step in expected[1:])  # some episodes ended, and were reset
    for i, (a, b) in enumerate(zip(expected, got)):
        assert data_equivalence(a, b), f"step {i}"
        assert native.observation_space.contains(b[0])
    sync.close()
    native.close()


def test_the_step_limit_comes_from_the_registration_and_a_partial_reset_resets_only_those_envs():
    native = gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert native.unwrapped.max_episode_steps == 500
    native.reset(seed=0)
    for _ in range(3):
        native.step(np.array([4, 4]))  # up, up, up: both out on the track
    obs, info = native.reset(options={"reset_mask": np.array([True, False])})
    assert obs["task"][:, 1].tolist() == [0, 3] and info["_steps"].tolist() == [True, False]
    assert info["steps"].tolist() == [0, 0]


def test_bad_arguments_are_refused_naming_them():
    with pytest.raises(ValueError, match="user: 2 indices for 3 envs; expected one, or one per env"):
        FaceValuingVectorEnv(3, user=[0, 1])
    with pytest.raises(ValueError, match="num_envs 0: expected a whole number of at least 1"):
        FaceValuingVectorEnv(0)
    envs = FaceValuingVectorEnv(2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions of shape \(3,\): expected one action per env, \(2,\)"):
        envs.step(np.zeros(3, dtype=int))


def test_it_pickles_and_the_copy_goes_on_as_the_original():
    envs = FaceValuingVectorEnv(2, max_steps=10)
    envs.reset(seed=1)
    envs.step(np.array([0, 4]))
    copy = pickle.loads(pickle.dumps(envs))
    for actions in ([4, 4], [5, 1], [4, 4], [4, 4]):
        assert data_equivalence(envs.step(np.array(actions)), copy.step(np.array(actions)))
