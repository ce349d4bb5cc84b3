"""Simulated users: what one user sees, does and shows (``user.py``) and its
face (``face.py``). The named populations they are drawn from, and
``make_user``, are in ``engine.world.populations``.
"""

from ..populations import POPULATIONS, make_population, make_user
from .user import SimulatedUser, UserConfig, View, user_seed

__all__ = ["POPULATIONS", "SimulatedUser", "UserConfig", "View", "make_population", "make_user", "user_seed"]
