"""Off-the-shelf agents train on FaceValuing-v0: stable-baselines3's checker
and make_vec_env (in this process and in subprocesses) on every id, and a
few hundred steps of sb3-contrib's MaskablePPO. Needs the baselines
extra (``pip install -e '.[baselines]'``); skipped without it."""

import importlib.util
from pathlib import Path

import gymnasium as gym
import pytest

import facevalue.engine.envs  # noqa: F401  (registers the ids)

pytestmark = pytest.mark.baselines
sb3_contrib = pytest.importorskip("sb3_contrib", reason="the baselines extra is not installed")

from sb3_contrib import MaskablePPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.logger import Logger  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv  # noqa: E402

from facevalue.engine.envs import ENVS  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[3] / "docs/examples/maskable_ppo.py"


@pytest.mark.parametrize("env_id", list(ENVS))
def test_stable_baselines3_checks_every_id_without_a_warning(env_id, recwarn):
    check_env(gym.make(env_id).unwrapped, warn=True)
    assert not [w for w in recwarn if "stable_baselines3" in w.filename], [str(w.message) for w in recwarn]


@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
@pytest.mark.parametrize("env_id", list(ENVS))
def test_make_vec_env_builds_every_id_in_this_process_and_in_subprocesses(env_id, vec_env_cls):
    # make_vec_env asks for render_mode="rgb_array" (the env warns and renders nothing); a subprocess imports
    # the module the id names, which registers it
    venv = make_vec_env(f"facevalue.engine.envs:{env_id}", n_envs=2, seed=0, vec_env_cls=vec_env_cls,
                        env_kwargs={"max_steps": 20})
    try:
        obs = venv.reset()
        for _ in range(30):
            obs, rewards, dones, infos = venv.step([venv.action_space.sample() for _ in range(2)])
        assert rewards.shape == (2,) and len(infos) == 2 and venv.observation_space.contains(
            {k: v[0] for k, v in obs.items()})
    finally:
        venv.close()


def test_maskable_ppo_learns_for_a_few_hundred_steps_and_never_takes_a_masked_action():
    class Infos(BaseCallback):
        def __init__(self):
            super().__init__()
            self.infos = []

        def _on_step(self):
            self.infos.extend(self.locals["infos"])
            return True

    env = gym.make("facevalue/FaceValuing-v0", user=1, user_seed=0, grips=4, max_steps=100)
    model = MaskablePPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=2, seed=0, device="cpu")
    model.set_logger(Logger(None, []))  # no SB3-… folder left in the temp dir
    seen = Infos()
    model.learn(total_timesteps=320, callback=seen)
    assert model.num_timesteps >= 320 and len(seen.infos) >= 320
    assert not any(info["unavailable_action"] for info in seen.infos)
    assert any(info["pressed"] for info in seen.infos)  # the reward reached it
    assert any("episode" in info for info in seen.infos)  # SB3's own Monitor key, free of ours


def test_the_example_trains_a_fresh_agent_per_user_with_the_pilots_seeds():
    spec = importlib.util.spec_from_file_location("maskable_ppo", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    run = example.train_one_user(user=0, seed=0, grips=2, episodes=1, n_steps=64)
    assert len(run["steps"]) == len(run["presses"]) == 1 and all(s > 0 for s in run["steps"])
    summary = example.summarise([run])
    assert summary["total_steps"] == [sum(run["steps"])] and summary["presses"] == [sum(run["presses"])]
