"""``facevalue bench env``: steps per second of ``facevalue/FaceValuing-v0``,
one env made by ``gymnasium.make``, and ``envs`` of them in ``SyncVectorEnv``
and in the native vector env (``make_vec(..., vectorization_mode=
"vector_entry_point")``): every env's task and simulated user stepped, no agent.

Each is given the same actions, drawn up front uniformly from the action
space (masked ones too: a step in which nothing moves), so that what is timed
is the env alone; an env-step is one env's step, so a vector step of ``envs``
envs counts ``envs``. Each measure is the median of ``repeats`` runs.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from .machine import machine

ID = "facevalue/FaceValuing-v0"


def _single(steps: int, actions: np.ndarray, seed: int) -> float:
    import gymnasium as gym

    env = gym.make(ID)
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions[:steps, 0]:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def _vector(mode: str, envs: int, steps: int, actions: np.ndarray, seed: int) -> float:
    import gymnasium as gym

    vector = gym.make_vec(ID, num_envs=envs, vectorization_mode=mode)
    vector.reset(seed=seed)
    rows = max(1, steps // envs)
    start = time.perf_counter()
    for row in actions[:rows]:
        vector.step(row)
    elapsed = time.perf_counter() - start
    vector.close()
    return rows * envs / elapsed


def bench_env(steps: int = 10_000, envs: int = 64, repeats: int = 3, seed: int = 0) -> dict:
    """Env-steps per second of one env, of ``envs`` in ``SyncVectorEnv`` and
    of ``envs`` in the native vector env, about ``steps`` env-steps each run;
    the native one's ratio to each."""
    import facevalue.engine.envs  # noqa: F401  (registers the ids)

    if steps < envs:
        raise ValueError(f"steps {steps}: expected at least envs ({envs}), a vector step's worth")
    rng = np.random.default_rng(seed)
    n_actions = 6  # 4 grips, up, down: the id's default task
    actions = rng.integers(n_actions, size=(max(steps, steps // envs + 1), envs))
    runs: dict[str, list[float]] = {"single": [], "sync": [], "native": []}
    for _ in range(repeats):
        runs["single"].append(_single(steps, actions, seed))
        runs["sync"].append(_vector("sync", envs, steps, actions, seed))
        runs["native"].append(_vector("vector_entry_point", envs, steps, actions, seed))
    median = {name: statistics.median(values) for name, values in runs.items()}
    return {
        "env": ID,
        "envs": envs,
        "steps": steps,
        "repeats": repeats,
        "single_steps_per_second": round(median["single"]),
        "sync_vector_steps_per_second": round(median["sync"]),
        "native_vector_steps_per_second": round(median["native"]),
        "native_over_single": round(median["native"] / median["single"], 2),
        "native_over_sync": round(median["native"] / median["sync"], 2),
        "target_native_over_single": 10,
        "runs": {name: [round(v) for v in values] for name, values in runs.items()},
        "machine": machine(),
    }
