"""Simulated users: what one user sees, does and shows (``user.py``) and its
face (``face.py``). What a user sees (``View``) is in ``engine.world.judges``;
the named populations they are drawn from, and ``make_user``, are in
``engine.world.populations``.
"""

from .user import SimulatedUser, UserConfig, user_seed

__all__ = ["SimulatedUser", "UserConfig", "user_seed"]
