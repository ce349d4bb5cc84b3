"""What the registered envs (``facevalue/…-v0``) show an agent of a task:
the task's state without its constant entries, the object as the agent asks
(``object_encoding``), and with ``mask_in_obs`` the actions open now.

The tasks' own observation, ``[object, grip, position, locked]`` (Clever
Hans: ``[question, count, 0, 0]``), is what the project's agents read and
stays as it is; this is a view of it, for agents from elsewhere:

- ``none``: no object. In the infinite setting (and in Clever Hans) each
  object is new, so its number tells an agent nothing of the user's grip.
- ``index``: the object's number, the first entry of ``task`` (the tasks'
  own layout, what the project's agents read); a client that one-hots
  discrete entries (``FlattenObservation``, stable-baselines3) one-hots it,
  1024 wide in the infinite setting.
- ``onehot``: the object as its own key, a float32 one-hot.
- ``auto`` (the default): ``onehot`` with a fixed set of objects, ``none``
  when each object is new: the smallest flat observation that loses nothing.

An entry that can take one value only (one grip, one object, Clever Hans'
position and lock) says nothing and is left out. ``encode`` takes one
observation or a batch of them (the vector env's), in numpy.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from .task import CleverHansEnv, CountingConfig, GripSelectionEnv, TaskConfig

OBJECT_ENCODINGS = ("auto", "none", "index", "onehot")


def check_object_encoding(encoding: str) -> str:
    if encoding not in OBJECT_ENCODINGS:
        raise ValueError(f"object_encoding {encoding!r}: expected one of {', '.join(OBJECT_ENCODINGS)}")
    return encoding


class TaskObservation:
    """The observation's task part for a task whose own observation space is
    ``nvec`` (``[objects, …]``): its spaces (``spaces``) and values (``encode``)."""

    def __init__(self, nvec, infinite: bool, n_actions: int, object_encoding: str = "auto",
                 mask_in_obs: bool = False) -> None:
        check_object_encoding(object_encoding)
        if object_encoding == "auto":
            object_encoding = "none" if infinite else "onehot"
        nvec = [int(n) for n in nvec]
        self.objects = nvec[0]
        #: The encoding in use (``auto`` resolved; ``none`` when there is one object).
        self.object_encoding = object_encoding if self.objects > 1 else "none"
        self.n_actions = n_actions
        self.mask_in_obs = bool(mask_in_obs)
        first = 0 if self.object_encoding == "index" else 1
        #: The entries of the task's own observation that ``task`` keeps.
        self.entries = np.array([i for i in range(first, len(nvec)) if nvec[i] > 1], dtype=np.intp)
        self.task_nvec = [nvec[i] for i in self.entries]

    @classmethod
    def of(cls, config: TaskConfig | CountingConfig, object_encoding: str = "auto",
           mask_in_obs: bool = False) -> TaskObservation:
        """For a task's config (``None`` objects: each one new)."""
        env = GripSelectionEnv(config) if isinstance(config, TaskConfig) else CleverHansEnv(config)
        return cls(env.observation_space.nvec, config.objects is None, config.n_actions, object_encoding,
                   mask_in_obs)

    def spaces(self) -> dict[str, gym.Space]:
        spaces: dict[str, gym.Space] = {"task": gym.spaces.MultiDiscrete(self.task_nvec)}
        if self.object_encoding == "onehot":
            spaces["object"] = gym.spaces.Box(0.0, 1.0, shape=(self.objects,), dtype=np.float32)
        if self.mask_in_obs:
            spaces["action_mask"] = gym.spaces.Box(0, 1, shape=(self.n_actions,), dtype=np.int8)
        return spaces

    def encode(self, task_obs: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
        """``task_obs``: the task's own observation (``(4,)``, or ``(n, 4)`` for
        ``n`` envs); ``mask``: the action mask (``(n_actions,)`` or ``(n, n_actions)``)."""
        task_obs = np.asarray(task_obs)
        out = {"task": task_obs[..., self.entries].astype(np.int64)}
        if self.object_encoding == "onehot":
            index = task_obs[..., :1]
            onehot = np.zeros(index.shape[:-1] + (self.objects,), dtype=np.float32)
            np.put_along_axis(onehot, index, 1.0, axis=-1)
            out["object"] = onehot
        if self.mask_in_obs:
            out["action_mask"] = np.array(mask, dtype=np.int8)
        return out


class _Shown:
    """A task env (``GripSelectionEnv``, ``CleverHansEnv``) as its registered
    id shows it: a ``Dict`` observation of ``TaskObservation``."""

    def _show(self, object_encoding: str, mask_in_obs: bool) -> None:
        self.shown = TaskObservation(self.observation_space.nvec, self.config.objects is None,
                                     self.action_space.n, object_encoding, mask_in_obs)
        self.observation_space = gym.spaces.Dict(self.shown.spaces())

    def observation(self) -> dict:
        """The observation now (after a press too: it locks the agent)."""
        return self.shown.encode(self._obs(), self.action_mask())

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        return self.shown.encode(obs, info["action_mask"]), info

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return self.shown.encode(obs, info["action_mask"]), reward, terminated, truncated, info


class GripSelectionTask(_Shown, GripSelectionEnv):
    """``facevalue/GripSelection-v0``: the grip task alone, shown as ``TaskObservation``."""

    def __init__(self, config: TaskConfig | None = None, render_mode: str | None = None,
                 object_encoding: str = "auto", mask_in_obs: bool = False) -> None:
        super().__init__(config, render_mode=render_mode)
        self._show(object_encoding, mask_in_obs)


class CleverHansTask(_Shown, CleverHansEnv):
    """``facevalue/CleverHans-v0``: the counting task alone, shown as ``TaskObservation``."""

    def __init__(self, config: CountingConfig | None = None, render_mode: str | None = None,
                 object_encoding: str = "auto", mask_in_obs: bool = False) -> None:
        super().__init__(config, render_mode=render_mode)
        self._show(object_encoding, mask_in_obs)
