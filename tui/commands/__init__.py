"""The ``facevalue`` commands, one module each: each ``add(sub)`` adds its
parser(s), whose handlers import what they need only when they run (so
``--help`` loads neither numpy nor the engine's models)."""
