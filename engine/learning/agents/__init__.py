"""The named agents the app and the pilot runner share.

An agent is a learner plus what it perceives: ``face-*`` agents see the
user's face (the thesis' face valuing), ``task-*`` agents see the object and
their grip (the reward-only baseline); ``engine.names.AGENTS`` says which is
which. ``AgentConfig`` holds everything that varies between agents of one
kind; ``engine.learning.variants`` names the settings the pilot compares.
"""

from facevalue.engine.learning.agents.agent import Agent, make_agent
from facevalue.engine.learning.agents.config import AgentConfig
from facevalue.engine.learning.agents.perception import Percept
from facevalue.engine.names import AGENT_NAMES, ORACLE

__all__ = ["AGENT_NAMES", "ORACLE", "Agent", "AgentConfig", "Percept", "make_agent"]
