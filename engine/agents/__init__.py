"""The named agents the app and the pilot runner share.

An agent is a learner plus what it perceives: ``face-*`` agents see only the
user's face (the thesis' face valuing), ``task-*`` agents see only the object
and their grip (the reward-only baseline).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.agents.actor_critic import ActorCriticAgent, ActorCriticConfig
from engine.agents.base import StepValues
from engine.agents.sarsa import SarsaAgent, SarsaConfig
from engine.features import FaceFeatureConfig, FaceFeatures, TaskFeatures
from engine.task import TaskConfig

AGENT_NAMES = ("face-sarsa", "task-sarsa", "face-ac", "task-ac")
#: Calibration only: tabular Sarsa told whether its grip is the user's, and
#: seeing whether it is at the station and which grip it holds (so that
#: re-selecting it can be learned to be a no-op): one feature of 4 × grips,
#: no bias, nothing shared between states. It shows what the user's press
#: policy makes learnable.
ORACLE = "oracle"


@dataclass(frozen=True)
class AgentConfig:
    sarsa: SarsaConfig = field(default_factory=SarsaConfig)
    actor_critic: ActorCriticConfig = field(default_factory=ActorCriticConfig)
    face: FaceFeatureConfig = field(default_factory=FaceFeatureConfig)


class Agent:
    """A named learner with its perception: ``features(obs, landmarks)``
    turns what the step loop has into the learner's active indices."""

    def __init__(self, name: str, learner, perceive) -> None:
        self.name = name
        self.learner = learner
        self._perceive = perceive
        self.face_present = True

    def features(self, obs: np.ndarray, landmarks) -> np.ndarray:
        return self._perceive(self, obs, landmarks)

    def start(self, x, mask) -> int:
        return self.learner.start(x, mask)

    def step(self, reward: float, x, mask) -> int:
        return self.learner.step(reward, x, mask)

    def end(self, reward: float) -> None:
        self.learner.end(reward)

    @property
    def last(self) -> StepValues:
        return self.learner.last


def make_agent(name: str, task: TaskConfig, rng: np.random.Generator,
               config: AgentConfig | None = None, grip_is_right=None) -> Agent:
    """``grip_is_right(obs)`` is the oracle's privileged sight, needed by it alone."""
    config = config or AgentConfig()
    if name == ORACLE:
        if grip_is_right is None:
            raise ValueError("the oracle agent needs grip_is_right")
        learner = SarsaAgent(4 * task.grips, task.n_actions, config.sarsa, rng)

        def oracle_sight(agent: Agent, obs, landmarks):
            return np.array([(2 * bool(grip_is_right(obs)) + (obs[2] == 0)) * task.grips + obs[1]])
        return Agent(name, learner, oracle_sight)
    if name not in AGENT_NAMES:
        raise ValueError(f"unknown agent {name!r}: expected one of {', '.join(AGENT_NAMES + (ORACLE,))}")
    perception, algorithm = name.split("-")
    if perception == "face":
        features = FaceFeatures(config.face)

        def perceive(agent: Agent, obs, landmarks):
            x = features(landmarks)
            agent.face_present = features.last_face_present
            return x
    else:
        features = TaskFeatures(task.grips, task.objects)

        def perceive(agent: Agent, obs, landmarks):
            return features(int(obs[0]), int(obs[1]))

    if algorithm == "sarsa":
        learner = SarsaAgent(features.size, task.n_actions, config.sarsa, rng)
    else:
        learner = ActorCriticAgent(features.size, task.n_actions, config.actor_critic, rng)
    return Agent(name, learner, perceive)
