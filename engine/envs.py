"""facevalue's Gymnasium ids, registered on import of this module:
``gymnasium.make("facevalue/FaceValuing-v0")`` after ``import facevalue.engine.envs``
(or ``gymnasium.make("facevalue.engine.envs:facevalue/FaceValuing-v0")`` with no import).

Entry points are strings, so registering loads none of the envs' modules.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium as gym

if TYPE_CHECKING:
    from .world.task import CleverHansEnv, GripSelectionEnv

NAMESPACE = "facevalue"

#: Each id and what builds it (keyword arguments as in the builders' signatures).
ENVS = {
    f"{NAMESPACE}/GripSelection-v0": "facevalue.engine.envs:grip_selection",
    f"{NAMESPACE}/CleverHans-v0": "facevalue.engine.envs:clever_hans",
    f"{NAMESPACE}/FaceValuing-v0": "facevalue.engine.run.face_valuing:FaceValuingEnv",
}


def grip_selection(grips: int = 4, objects: int | None = 4, track_length: int = 10, max_steps: int = 500,
                   render_mode: str | None = None) -> GripSelectionEnv:
    """The grip task alone (its reward is always 0: the user's presses are
    ``env.press()``); the preferred grips are drawn from the reset's seed."""
    from .world.task import GripSelectionEnv, TaskConfig

    return GripSelectionEnv(TaskConfig(grips=grips, objects=objects, track_length=track_length, max_steps=max_steps),
                            render_mode=render_mode)


def clever_hans(answers: int = 5, max_steps: int = 500, render_mode: str | None = None) -> CleverHansEnv:
    """The counting task alone; the user's numbers are drawn from the reset's seed."""
    from .world.task import CleverHansEnv, CountingConfig

    return CleverHansEnv(CountingConfig(answers=answers, max_steps=max_steps), render_mode=render_mode)


def register_envs() -> None:
    """Registers every id once (a second import, or a reload, changes nothing)."""
    for env_id, entry_point in ENVS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point)


register_envs()
