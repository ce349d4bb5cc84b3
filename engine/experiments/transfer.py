"""Chapter 6's transfer: the user's value function, carried to a new task.

A face-valuing agent first learns with a user on the grip task (infinite
objects, ``SOURCE_GRIPS`` grips, 15 episodes), and with it a critic: what
the user's face says about how things are going. The critic is then handed
to a fresh agent in another setting: the grip task with another number of
grips, or the Clever Hans task (count to the number the user has in mind),
where the same face still means "good" and "bad". ``fresh`` is the same
agent with a critic that starts from nothing, with the same user and the
same task seed.

Which agent (``transfer_agent``): the thesis' is the actor-critic, whose
actor learns from its critic's TD errors. The tuned one is Sarsa with the
critic as the potential of its reward shaping (``SarsaWithCritic``): an
actor-critic's actor learns too slowly from a noisy face to profit from a
good critic (docs/results/transfer.md).

Both critics see only what carries between tasks: the face and the agent's
own history (no object or grip one-hots, whose sizes belong to one task).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..learning.agents import AgentConfig, make_agent
from ..names import AGENTS
from ..run.session import Episode, Session
from ..world.task import TaskConfig
from ..world.populations import make_user
from .jobs import JobResult

SOURCE_GRIPS = 4


def transfer_agent(variant_name: str) -> str:
    """The agent that learns, and is handed, the critic (module docstring)."""
    return "face-ac" if variant_name == "thesis" else "face-sarsa"


def portable(config: AgentConfig, task, agent: str, learning_critic: bool = False) -> AgentConfig:
    """The agent settings that carry between tasks (see module docstring);
    ``learning_critic``: the source task's Sarsa, which learns its critic
    beside it (shaped by a critic still learning, its critic was worse)."""
    sarsa_critic = ("beside" if learning_critic else "shaping") if AGENTS[agent].learns == "sarsa" else "none"
    config = replace(config, task_features=False, sarsa_critic=sarsa_critic)
    if not task.grips:  # Clever Hans taps: no grips to wait on or to make relative
        config = replace(config, relative_grips=False, wait_steps=0)
    return config


def train_critic(agent_name: str, config: AgentConfig, population: str, user: int, seed: int, episodes: int,
                 rng: np.random.Generator, task_seed: int, max_steps: int = 500) -> tuple[np.ndarray, dict]:
    """The critic's weights after ``episodes`` on the source task with the
    user, and the face features' per-user state they were learned on."""
    source = TaskConfig(grips=SOURCE_GRIPS, objects=None, max_steps=max_steps)
    agent = make_agent(agent_name, source, rng, portable(config, source, agent_name, learning_critic=True))
    Session(source, agent, make_user(population, user, seed), episodes=episodes, seed=task_seed).run()
    return agent.learner.critic.weights, agent.face.state()


def run_transfer(which: str, task, config: AgentConfig, population: str, user: int, seed: int,
                 episodes: int, rng: np.random.Generator, train_seed: int, test_seed: int, *,
                 agent_name: str, on_step=None, on_episode=None) -> list[Episode]:
    """``which`` is ``transferred`` or ``fresh``; returns the test session's
    episodes. ``agent_name``: ``transfer_agent(variant)``."""
    if which not in ("transferred", "fresh"):
        raise ValueError(f"unknown transfer agent {which!r}: expected 'transferred' or 'fresh'")
    agent = make_agent(agent_name, task, rng, portable(config, task, agent_name))
    if which == "transferred":
        # the training draws depend on (seed, user) alone: one critic per user,
        # whichever setting it is handed to
        trainer = np.random.default_rng([seed, user, train_seed])
        weights, face_state = train_critic(agent_name, config, population, user, seed, episodes, trainer,
                                           train_seed, task.max_steps)
        agent.learner.critic.set_weights(weights)
        agent.face.set_state(face_state)
    session = Session(task, agent, make_user(population, user, seed), episodes=episodes, seed=test_seed,
                      on_step=on_step, on_episode=on_episode)
    return session.run()


def transfer_job(job) -> JobResult:
    """``transfer``'s two agents: ``transferred``, a fresh face agent
    (``transfer_agent(job.variant)``) given the critic learned with user
    ``job.user`` in the source setting; ``fresh``, the same agent with a
    critic from scratch. Both meet the same user and the same task seed;
    only the test session is returned (and recorded)."""
    import time

    from ..run.builder import open_record

    start = time.process_time()
    task = job.setting.task_config(job.max_steps)
    spec = job.user_spec()
    recorder = open_record(task, spec, spec.make(), job.header(source_task=job.source_seed()), job.record_dir,
                           job.record_name)
    try:
        episodes = run_transfer(job.agent, task, job.config, job.population, job.user, job.seed, job.episodes,
                                np.random.default_rng(job.agent_seed()), train_seed=job.source_seed(),
                                test_seed=job.env_seed(), agent_name=transfer_agent(job.variant),
                                on_step=recorder and recorder.write_step, on_episode=recorder and recorder.write_episode)
    finally:
        if recorder is not None:
            recorder.close()
    return JobResult.of(episodes, start, recorder and recorder.path)
