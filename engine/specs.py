"""Small specs that the configs of a pilot, a sweep, a live session and the
Gymnasium env are made of: each checks itself once, when it is made, and
names what is wrong in one line. Cheap to import (no numpy): the command
line reads the configs' fields and their ``#:`` comments for its options.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .errors import ConfigError
from .learning.variants import VARIANTS, set_option, variant
from .names import sees_face
from .world.populations import check_population, make_user

if TYPE_CHECKING:
    from .learning.agents import AgentConfig
    from .world.users import SimulatedUser


@dataclass(frozen=True)
class AgentSpec:
    """The agents' settings: a variant, and changes to its face agents'."""

    #: ``engine.learning.variants.VARIANTS``'s name.
    variant: str = "tuned"
    #: Changes to the face agents' settings, ``KEY=VALUE`` (``--set``).
    changes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant {self.variant!r}: expected one of {', '.join(VARIANTS)}")
        for change in self.changes:
            if "=" not in change:
                raise ConfigError("set", f"{change}: expected KEY=VALUE, e.g. wait_steps=0")
        self.config("face-sarsa")  # refuses a bad key or value now, not in a worker later

    def config(self, agent: str) -> AgentConfig:
        """The named agent's settings: the variant's, with the changes if it sees the face."""
        config = variant(self.variant, agent)
        if sees_face(agent):
            for change in self.changes:
                key, _, value = change.partition("=")
                config = set_option(config, key.strip(), value.strip())
        return config


def _whole(value) -> bool:
    """An integer 0 or more (numpy's too; not a bool)."""
    return hasattr(type(value), "__index__") and not isinstance(value, bool) and value >= 0


@dataclass(frozen=True)
class UserSpec:
    """Who gives the feedback: a person at the screen (``population`` is
    ``None``), or simulated user ``index`` of ``population`` from ``seed``."""

    population: str | None = None
    index: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.population is not None:
            check_population(self.population)
        if not _whole(self.index):
            raise ValueError(f"user {self.index!r}: expected a user index, an integer 0 or more")
        if not _whole(self.seed):
            raise ValueError(f"user_seed {self.seed!r}: expected an integer 0 or more")

    @property
    def simulated(self) -> bool:
        return self.population is not None

    def make(self) -> SimulatedUser | None:
        return make_user(self.population, self.index, self.seed) if self.simulated else None
