"""Records as a Minari dataset (engine.run.minari_dataset): a record's
episodes are the transitions FaceValuing-v0 gives for the same user, task
seed and actions, and the dataset reads back in Minari with the env's
spaces (the Minari tests skip without the minari extra)."""

from __future__ import annotations

import json
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest

from facevalue.engine.learning.agents import Percept
from facevalue.engine.learning.agents.base import StepValues
from facevalue.engine.run import minari_dataset
from facevalue.engine.run.builder import UserSpec, build_session
from facevalue.engine.run.face_valuing import FaceValuingEnv
from facevalue.engine.run.record import read_session
from facevalue.engine.world.task import TaskConfig

TASK = TaskConfig(grips=3, objects=None, max_steps=40)
USER, SEED, EPISODES = ("default", 1, 0), 5, 4


class Wanders:
    """At the station picks a grip now and then, else goes up; away, up when it
    may and down when locked (or now and then): grips chosen first, presses,
    locks, grasps and cut-offs. Seeded: the same actions every run."""

    name = "wanders"
    last = StepValues(value=0.0, td_error=0.0)

    def __init__(self, task: TaskConfig) -> None:
        self.task, self.rng = task, np.random.default_rng(3)

    def perceive(self, obs, landmarks, reward=0.0, info=None):
        return Percept(np.array([0]), face_present=landmarks is not None)

    def _choose(self, mask) -> int:
        t = self.task
        if mask[0] and self.rng.random() < 0.5:  # at the station
            return int(self.rng.integers(t.grips))
        if mask[t.up] and self.rng.random() < 0.9:
            return t.up
        return t.down if mask[t.down] else t.up

    def start(self, x, mask):
        return self._choose(mask)

    def step(self, reward, x, mask):
        return self._choose(mask)

    def end(self, reward):
        pass

    def truncate(self, reward, x, mask):
        pass


def make_record(folder: Path, task: TaskConfig = TASK, name: str = "r.jsonl") -> Path:
    built = build_session(task, Wanders(task), UserSpec(*USER), episodes=EPISODES, seed=SEED, record_dir=folder,
                          record_name=name, header={"agent": "wanders", "blind": False, "app": "facevalue pilot",
                                                    "seed": SEED, "episodes": EPISODES})
    built.session.run()
    built.close()
    return built.record_path


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    return read_session(make_record(tmp_path_factory.mktemp("records")))


def through_the_env(episodes: list) -> list[dict]:
    """Each episode's actions stepped in FaceValuing-v0 with the record's user and task seed."""
    env = FaceValuingEnv(population=USER[0], user=USER[1], user_seed=USER[2], grips=TASK.grips,
                         objects=TASK.objects, max_steps=TASK.max_steps, mask_in_obs=True)
    got = []
    for k, episode in enumerate(episodes):
        obs, _ = env.reset(seed=SEED if k == 0 else None)
        observations, rewards, terminations, truncations = [obs], [], [], []
        for action in episode.actions:
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(obs)
            rewards.append(reward)
            terminations.append(terminated)
            truncations.append(truncated)
        got.append({"observations": {key: np.array([o[key] for o in observations]) for key in obs},
                    "rewards": rewards, "terminations": terminations, "truncations": truncations})
    return got


def test_a_records_episodes_are_the_envs_transitions(record):
    episodes, left_out = minari_dataset.episodes(record, TASK)
    assert not left_out and len(episodes) == EPISODES
    assert sum(e.truncations.any() for e in episodes) and sum(e.terminations.any() for e in episodes)
    assert any((e.rewards < 0).any() for e in episodes)
    assert any((e.observations["task"][:, -1] == 1).any() for e in episodes)  # locked after a press
    space = FaceValuingEnv(grips=TASK.grips, objects=TASK.objects, max_steps=TASK.max_steps,
                           mask_in_obs=True).observation_space
    for mine, env in zip(episodes, through_the_env(episodes)):
        assert set(mine.observations) == set(env["observations"]) == set(space.spaces)
        assert mine.rewards.tolist() == env["rewards"]
        assert mine.terminations.tolist() == env["terminations"] and mine.truncations.tolist() == env["truncations"]
        for key, want in env["observations"].items():
            got = mine.observations[key]
            assert got.shape == want.shape and got.dtype == want.dtype, key
            if key == "landmarks":  # the record keeps 0.01 px
                np.testing.assert_allclose(got, want, atol=0.0051)
            elif key == "task" and mine.actions[0] < TASK.grips:
                # the grip an episode started with is not in a record: observation 0 shows the grip chosen
                assert (got[1:] == want[1:]).all() and (got[0, 1:] == want[0, 1:]).all()
            else:
                assert (got == want).all(), key
        assert all(space.contains({k: v[t] for k, v in mine.observations.items()}) for t in range(len(mine.actions) + 1))


def test_an_episode_the_record_does_not_hold_whole_is_left_out_and_said(record, tmp_path):
    path = tmp_path / "cut.jsonl"
    lines = record.path.read_text(encoding="utf-8").splitlines()
    steps = [k for k, line in enumerate(lines) if '"type":"step"' in line and '"episode":1,' in line]
    del lines[steps[3]]  # a step of episode 1 gone
    last_step = max(k for k, line in enumerate(lines) if '"type":"step"' in line)
    path.write_text("\n".join(lines[:last_step]) + "\n", encoding="utf-8")  # the last episode cut off
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cut = read_session(path)
    episodes, left_out = minari_dataset.episodes(cut, TASK)
    assert [e.episode for e in episodes] == [0, 2]
    assert left_out == [f"{path}: episode 1 left out of the Minari dataset: a step line is missing (skipped by the "
                        "reader) or out of order",
                        f"{path}: episode 3 left out of the Minari dataset: unfinished (the record ends inside it)"]


def test_records_of_different_tasks_or_clever_hans_are_refused(record, tmp_path):
    other = read_session(make_record(tmp_path, TaskConfig(grips=2, objects=None, max_steps=40), "other.jsonl"))
    with pytest.raises(ValueError, match=r"a Minari dataset has one task: .*r.jsonl has 3 grips, a new object each "
                                         r"episode and 40 steps at most, .*other.jsonl 2 grips"):
        minari_dataset.one_task([record, other])
    hans = type(record)(path=Path("hans.jsonl"), header={**record.header, "task": {"answers": 5, "max_steps": 60}})
    with pytest.raises(ValueError, match="hans.jsonl: a Clever Hans session; facevalue/FaceValuing-v0 is the grip task"):
        minari_dataset.one_task([hans])


def test_the_dataset_reads_back_in_minari_with_the_envs_spaces(record, tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    folder, kept, said = minari_dataset.write([record], tmp_path / "out")
    assert folder == tmp_path / "out" / "facevalue" / "records-v0" and kept == EPISODES and not said
    assert "MINARI_DATASETS_PATH" not in __import__("os").environ or \
        __import__("os").environ["MINARI_DATASETS_PATH"] != str(tmp_path / "out")
    files = [p for p in folder.rglob("*") if p.is_file()]
    assert files and all(stat.S_IMODE(p.stat().st_mode) & 0o077 == 0 for p in files)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "out"))
    dataset = minari.load_dataset("facevalue/records-v0")
    env = dataset.recover_environment()
    assert dataset.total_episodes == EPISODES and dataset.total_steps == len(record.steps)
    assert dataset.observation_space == env.observation_space and dataset.action_space == env.action_space
    assert env.spec.kwargs["mask_in_obs"] is True and env.spec.kwargs["grips"] == TASK.grips
    mine, _ = minari_dataset.episodes(record, TASK)
    for got, want in zip(dataset.iterate_episodes(), mine):
        assert (got.actions == want.actions).all() and (got.rewards == want.rewards).all()
        assert (got.observations["landmarks"] == want.observations["landmarks"]).all()
        assert (got.truncations == want.truncations).all()
    metadata = json.loads((folder / "data" / "0" / "metadata.json").read_text())
    assert metadata["record"] == str(record.path) and metadata["record_episode"] == 0
    with pytest.raises(FileExistsError, match="an earlier dataset facevalue/records-v0"):
        minari_dataset.write([record], tmp_path / "out")
    assert minari_dataset.write([record], tmp_path / "out", force=True)[1] == EPISODES
