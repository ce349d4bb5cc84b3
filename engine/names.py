"""The registry of agents: each name the command line offers, with what it
sees, how it learns and its help, defined once and cheap to import (no
numpy): ``--help`` and option checks read it without loading the engine.
``learning.agents.make_agent`` builds them."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AgentKind:
    #: "face": the user's face (the thesis' face valuing); "task": the
    #: object and the grip (the baseline that learns from the presses alone).
    sees: str
    #: "sarsa" (Sarsa(λ), Algorithm 4) or "actor-critic" (Algorithm 5).
    learns: str
    #: One line for ``--help``.
    help: str


#: The four agents of the thesis' comparisons.
AGENTS = {
    "face-sarsa": AgentKind("face", "sarsa", "Sarsa(λ) over the face (the thesis' face valuing)"),
    "task-sarsa": AgentKind("task", "sarsa", "Sarsa(λ) over the object and the grip: learns from the presses alone"),
    "face-ac": AgentKind("face", "actor-critic", "actor-critic with a critic over the face (chapter 6)"),
    "task-ac": AgentKind("task", "actor-critic", "actor-critic over the object and the grip"),
}
AGENT_NAMES = tuple(AGENTS)
#: Calibration only: tabular Sarsa told whether its grip is the user's; it
#: shows what the user's press policy makes learnable.
ORACLE = "oracle"
#: ``facevalue run --agent blind``: one of ``AGENT_NAMES``, hidden until the end.
BLIND = "blind"


def sees_face(agent: str) -> bool:
    """Whether the named agent sees the face (the oracle does not)."""
    return agent in AGENTS and AGENTS[agent].sees == "face"
