"""The experiments: which settings, which agents, and how a job of each runs.

An *experiment* is a list of *settings* (a task: grips × objects); in each
setting every agent of the experiment's *pair* (compared blind: the user
model never knows which runs) and its calibration agents (the ``oracle``,
never in the t-test) run one session with each of the same simulated users.

Cheap to import (no numpy): the command line lists the experiments from here.
A setting is ``engine.experiments.setting``'s (below this, the jobs and the
transfer); each experiment runs its jobs with ``jobs.session_job`` or
``transfer.transfer_job``, imported when a job runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..names import ORACLE
from .setting import CLEVER_HANS, Setting

if TYPE_CHECKING:
    from ..specs import AgentSpec


@dataclass(frozen=True)
class Experiment:
    name: str
    description: str
    #: The two agents the t-test compares, (a, b): statistic is of a − b.
    pair: tuple[str, str]
    objects: tuple[int | None, ...]
    grips: tuple[int, ...] = (2, 4, 8)
    #: Agents reported beside the pair, not compared by the t-test.
    calibration: tuple[str, ...] = (ORACLE,)
    #: Settings of other tasks, after the grip settings.
    other_tasks: tuple[str, ...] = ()
    #: One line for ``facevalue pilot --help``.
    summary: str = ""

    @property
    def agents(self) -> tuple[str, ...]:
        return self.pair + self.calibration

    def settings(self, grips: Sequence[int] | None = None,
                 objects: Sequence[int | None] | None = None) -> list[Setting]:
        grips = tuple(grips) if grips else self.grips
        objects = tuple(objects) if objects else self.objects
        return [Setting(self.name, g, o) for o in objects for g in grips] + [
            Setting(self.name, None, None, task) for task in self.other_tasks]

    def learner_name(self, agent: str, variant_name: str) -> str:
        """The named agent (``engine.names.AGENT_NAMES``) that ``agent`` runs."""
        return agent

    def agent_config(self, agents: AgentSpec, agent: str):
        """``agents``' settings for ``agent`` (its learner's)."""
        return agents.config(self.learner_name(agent, agents.variant))

    def run_job(self, job):
        """One session of ``job`` (in whichever process the executor chose)."""
        from .jobs import session_job

        return session_job(job)

    def test_agent(self, agents: AgentSpec, agent: str, setting: Setting, max_steps: int) -> None:
        """Builds ``agent`` for ``setting`` as its jobs will, and drops it:
        settings it refuses together (``make_agent``'s checks) are refused
        here, before any worker starts, not in a worker's traceback."""
        import numpy as np

        from ..learning.agents import make_agent

        make_agent(agent, setting.task_config(max_steps), np.random.default_rng(0), self.agent_config(agents, agent))


@dataclass(frozen=True)
class TransferExperiment(Experiment):
    """Chapter 6's transfer (``engine.experiments.transfer``): its two agents,
    ``transferred`` and ``fresh``, are both the variant's transfer agent."""

    def learner_name(self, agent: str, variant_name: str) -> str:
        from .transfer import transfer_agent

        return transfer_agent(variant_name)

    def run_job(self, job):
        from .transfer import transfer_job

        return transfer_job(job)

    def test_agent(self, agents: AgentSpec, agent: str, setting: Setting, max_steps: int) -> None:
        """As ``Experiment.test_agent``, for both tasks the agent meets: the
        source task, where its critic is learned, and ``setting``."""
        import numpy as np

        from ..learning.agents import make_agent
        from ..world.task import TaskConfig
        from .transfer import SOURCE_GRIPS, portable, transfer_agent

        name, config = transfer_agent(agents.variant), self.agent_config(agents, agent)
        source = TaskConfig(grips=SOURCE_GRIPS, objects=None, max_steps=max_steps)
        make_agent(name, source, np.random.default_rng(0), portable(config, source, name, learning_critic=True))
        task = setting.task_config(max_steps)
        make_agent(name, task, np.random.default_rng(0), portable(config, task, name))


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment("grid", "Experiment 1 (§5.3): 2, 4, 8 objects × 2, 4, 8 grips, Sarsa(λ)",
                   ("face-sarsa", "task-sarsa"), objects=(2, 4, 8),
                   summary="Experiment 1, 2/4/8 objects x 2/4/8 grips, Sarsa"),
        Experiment("infinite", "Experiment 2 (§5.4): a new object every episode, Sarsa(λ)",
                   ("face-sarsa", "task-sarsa"), objects=(None,),
                   summary="Experiment 2, a new object every episode, 2/4/8 grips, Sarsa"),
        Experiment("actor-critic", "Chapter 6: the infinite setting with the actor-critic",
                   ("face-ac", "task-ac"), objects=(None,),
                   summary="chapter 6, the infinite setting with the actor-critic"),
        TransferExperiment(
            "transfer", "Chapter 6's transfer: a face critic learned with the user (infinite objects, "
            "4 grips, as many episodes), handed to a fresh agent with 2 or 8 grips or in the Clever Hans "
            "task, against a critic learned from scratch (thesis: the actor-critic's; tuned: shaping Sarsa)",
            ("transferred", "fresh"), objects=(None,), grips=(2, 8), calibration=(), other_tasks=(CLEVER_HANS,),
            summary="chapter 6, a face critic learned with 4 grips handed to a fresh agent with 2 or 8 grips "
                    "or in the Clever Hans task, against one from scratch"),
    )
}


def experiment(name: str) -> Experiment:
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}: expected one of {', '.join(EXPERIMENTS)}")
    return EXPERIMENTS[name]
