"""The named agents the app and the pilot runner share.

An agent is a learner plus what it perceives: ``face-*`` agents see the
user's face (the thesis' face valuing), ``task-*`` agents see the object and
their grip (the reward-only baseline); ``engine.names.AGENTS`` says which is
which. ``AgentConfig`` holds everything that varies between agents of one
kind; ``engine.learning.variants`` names the settings the pilot compares.
"""

from .agent import Agent, make_agent
from .config import AgentConfig
from .perception import Percept
from ...names import AGENT_NAMES, ORACLE

__all__ = ["AGENT_NAMES", "ORACLE", "Agent", "AgentConfig", "Percept", "make_agent"]
