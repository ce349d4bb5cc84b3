"""A setting: one task configuration of an experiment (grips × objects, or
the Clever Hans task). Below the catalog, the jobs and the transfer, which
all name it. Cheap to import (no numpy)."""

from __future__ import annotations

from dataclasses import dataclass

GRIP_TASK = "grip-selection"
CLEVER_HANS = "clever-hans"


@dataclass(frozen=True)
class Setting:
    """One task configuration of an experiment."""

    experiment: str
    #: Grips of the grip-selection task (``None`` for the Clever Hans task).
    grips: int | None
    #: ``None``: the infinite setting (a new object every episode).
    objects: int | None
    #: ``grip-selection`` or ``clever-hans`` (transfer's second task).
    task: str = GRIP_TASK

    @property
    def name(self) -> str:
        if self.task == CLEVER_HANS:
            return CLEVER_HANS
        objects = "infinite" if self.objects is None else f"objects-{self.objects}"
        return f"{objects}-grips-{self.grips}"

    def task_config(self, max_steps: int = 500):
        from ..world.task import CountingConfig, TaskConfig

        if self.task == CLEVER_HANS:
            return CountingConfig(max_steps=max_steps)
        return TaskConfig(grips=self.grips, objects=self.objects, max_steps=max_steps)
