"""facevalue's Gymnasium ids, registered on import of this module:
``gymnasium.make("facevalue/FaceValuing-v0")`` after ``import facevalue.engine.envs``
(or ``gymnasium.make("facevalue.engine.envs:facevalue/FaceValuing-v0")`` with no import).

Entry points are strings, so registering loads none of the envs' modules.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium as gym

if TYPE_CHECKING:
    from .world.observation import CleverHansTask, GripSelectionTask

NAMESPACE = "facevalue"

#: The step limit every id registers (``env.spec.max_episode_steps``):
#: the envs' own ``max_steps`` default, at which they truncate an episode.
MAX_EPISODE_STEPS = 500

#: Each id and what builds it (keyword arguments as in the builders' signatures).
ENVS = {
    f"{NAMESPACE}/GripSelection-v0": "facevalue.engine.envs:grip_selection",
    f"{NAMESPACE}/CleverHans-v0": "facevalue.engine.envs:clever_hans",
    f"{NAMESPACE}/FaceValuing-v0": "facevalue.engine.run.face_valuing:FaceValuingEnv",
}

#: The ids with a native vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``).
VECTOR_ENVS = {
    f"{NAMESPACE}/FaceValuing-v0": "facevalue.engine.run.face_valuing_vector:FaceValuingVectorEnv",
}


def grip_selection(grips: int = 4, objects: int | None = 4, track_length: int = 10,
                   max_steps: int = MAX_EPISODE_STEPS, render_mode: str | None = None,
                   object_encoding: str = "auto", mask_in_obs: bool = False) -> GripSelectionTask:
    """The grip task alone (its reward is always 0: the user's presses are
    ``env.press()``); the preferred grips are drawn from the reset's seed.
    The observation: ``engine.world.observation``."""
    from .world.observation import GripSelectionTask
    from .world.task import TaskConfig

    return GripSelectionTask(TaskConfig(grips=grips, objects=objects, track_length=track_length, max_steps=max_steps),
                             render_mode=render_mode, object_encoding=object_encoding, mask_in_obs=mask_in_obs)


def clever_hans(answers: int = 5, max_steps: int = MAX_EPISODE_STEPS, render_mode: str | None = None,
                object_encoding: str = "auto", mask_in_obs: bool = False) -> CleverHansTask:
    """The counting task alone; the user's numbers are drawn from the reset's seed."""
    from .world.observation import CleverHansTask
    from .world.task import CountingConfig

    return CleverHansTask(CountingConfig(answers=answers, max_steps=max_steps), render_mode=render_mode,
                          object_encoding=object_encoding, mask_in_obs=mask_in_obs)


def register_envs() -> None:
    """Registers every id once (a second import, or a reload, changes nothing)."""
    for env_id, entry_point in ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=MAX_EPISODE_STEPS,
                         vector_entry_point=VECTOR_ENVS.get(env_id))


register_envs()
