"""``facevalue bench learner``: steps per second of each named agent."""

from __future__ import annotations

import time

import numpy as np

from ..learning.agents import AGENT_NAMES, make_agent
from ..landmarks import template_face
from ..world.task import GripSelectionEnv, TaskConfig
from .machine import machine


def _noisy_faces(rng: np.random.Generator) -> np.ndarray:
    """256 jittered copies of one face in pixels: frames to cycle through."""
    face = template_face() * 200 + 100
    return face + rng.normal(0, 2.0, size=(256, *face.shape))


def _time_agent(name: str, steps: int, grips: int, seed: int, config=None) -> dict:
    """Runs the agent on the task with a noisy face and random presses, so
    that features, action choice, learning and episode ends are all timed."""
    rng = np.random.default_rng(seed)
    task = TaskConfig(grips=grips, objects=None)
    env = GripSelectionEnv(task)
    agent = make_agent(name, task, rng, config)
    faces = _noisy_faces(rng)
    presses = rng.random(steps) < 0.05
    obs, info = env.reset(seed=seed)
    action = agent.start(agent.features(obs, faces[0]), info["action_mask"])
    episodes = 0
    start = time.perf_counter()
    for t in range(steps):
        obs, reward, terminated, truncated, info = env.step(action)
        if presses[t]:
            reward += env.press()
            info["action_mask"] = env.action_mask()
        if terminated or truncated:
            if terminated:
                agent.end(reward)
            else:
                agent.truncate(reward, agent.features(obs, faces[t % 256]), info["action_mask"])
            episodes += 1
            obs, info = env.reset()
            action = agent.start(agent.features(obs, faces[t % 256]), info["action_mask"])
        else:
            action = agent.step(reward, agent.features(obs, faces[t % 256]), info["action_mask"])
    elapsed = time.perf_counter() - start
    return {
        "steps_per_second": round(steps / elapsed),
        "steps": steps,
        "episodes": episodes,
        "features": agent.learner.n_features,
        "actions": agent.learner.n_actions,
    }


def _learner_only(name: str, steps: int, grips: int, seed: int, config=None) -> float:
    """Steps/s of feature construction + learner alone, without the task."""
    rng = np.random.default_rng(seed)
    task = TaskConfig(grips=grips, objects=None)
    agent = make_agent(name, task, rng, config)
    faces = _noisy_faces(rng)
    obs = np.array([0, 0, 0, 0])
    mask = np.ones(task.n_actions, dtype=np.int8)
    agent.start(agent.features(obs, faces[0]), mask)
    start = time.perf_counter()
    for t in range(steps):
        agent.step(-1.0 if t % 20 == 0 else 0.0, agent.features(obs, faces[t % 256]), mask)
    return steps / (time.perf_counter() - start)


class DenseSarsaReference:
    """The straightforward Sarsa(λ) the benchmark compares the learner with:
    the thesis' settings (``SarsaConfig()``) over a dense feature vector,
    with accumulating traces and weights held and updated in full every step
    (features × actions of each). Not an agent: only ``_dense_reference``
    runs it."""

    def __init__(self, n_features: int, n_actions: int, rng: np.random.Generator) -> None:
        from ..learning.agents.sarsa import SarsaConfig

        self.config = c = SarsaConfig()
        self.rng = rng
        self.decay = c.gamma * c.lam
        self.w = np.zeros((n_features, n_actions))
        self.e = np.zeros((n_features, n_actions))
        self._sa: tuple[np.ndarray, int] | None = None

    def _choose(self, x: np.ndarray, mask) -> tuple[int, float]:
        from ..learning.agents.base import available_actions, epsilon_greedy

        if x.ndim != 1 or x.shape[0] != self.w.shape[0] or not np.isfinite(x).all():
            raise ValueError(f"features must be a finite vector of {self.w.shape[0]}, got shape {x.shape}")
        q = x @ self.w
        a = epsilon_greedy(q, available_actions(mask), self.config.epsilon, self.rng)
        return a, float(q[a])

    def start(self, x: np.ndarray, mask) -> int:
        a, _ = self._choose(x, mask)
        self._sa = (x, a)
        return a

    def step(self, reward: float, x: np.ndarray, mask) -> int:
        a, q_next = self._choose(x, mask)
        (x_last, a_last) = self._sa
        delta = reward + self.config.gamma * q_next - float(x_last @ self.w[:, a_last])
        self.e *= self.decay
        self.e[:, a_last] += x_last
        self.w += (self.config.alpha / (float(x_last @ x_last) or 1.0) * delta) * self.e
        self._sa = (x, a)
        return a


def _dense_reference(steps: int, grips: int, seed: int) -> float:
    """Steps/s of the straightforward implementation, for the ratio: the same
    face features as a dense 0/1 vector, and traces and weights updated in
    full every step (10 × 9201 of each)."""
    from ..learning.features import FaceFeatures

    rng = np.random.default_rng(seed)
    face_features = FaceFeatures()
    task = TaskConfig(grips=grips, objects=None)
    learner = DenseSarsaReference(face_features.size, task.n_actions, rng)
    faces = _noisy_faces(rng)
    mask = np.ones(task.n_actions, dtype=np.int8)

    def dense(landmarks):
        x = np.zeros(face_features.size)
        x[face_features(landmarks)] = 1.0
        return x

    learner.start(dense(faces[0]), mask)
    start = time.perf_counter()
    for t in range(steps):
        learner.step(-1.0 if t % 20 == 0 else 0.0, dense(faces[t % 256]), mask)
    return steps / (time.perf_counter() - start)


def bench_learner(steps: int = 20000, grips: int = 8, seed: int = 0, repeats: int = 3) -> dict:
    from ..learning.variants import variant

    results = {}
    # the thesis' agents, and the tuned face agent the app runs by default
    # (its expression basis costs more a frame than the thesis' tiles)
    for label, name, config in [*((n, n, None) for n in AGENT_NAMES),
                                ("face-sarsa-tuned", "face-sarsa", variant("tuned", "face-sarsa"))]:
        runs = [_time_agent(name, steps, grips, seed + r, config) for r in range(repeats)]
        median = sorted(runs, key=lambda r: r["steps_per_second"])[repeats // 2]
        median["learner_only_steps_per_second"] = round(
            float(np.median([_learner_only(name, steps, grips, seed + r, config) for r in range(repeats)])))
        median["repeats"] = repeats
        results[label] = median
    dense = float(np.median([_dense_reference(max(steps // 10, 100), grips, seed + r) for r in range(repeats)]))
    results["face-sarsa"]["dense_traces_steps_per_second"] = round(dense)
    results["face-sarsa"]["speedup_over_dense_traces"] = round(results["face-sarsa"]["learner_only_steps_per_second"] / dense, 1)
    results["machine"] = {**machine(), "numpy": np.__version__}
    return results
