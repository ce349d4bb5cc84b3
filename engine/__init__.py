"""facevalue's engine: the task, features, learners and the step loop.

Pure Python + numpy: nothing here imports ``textual`` or ``tui``, so the
pilot runner, the benchmarks and any other front end can use it headless.
"""

__version__ = "0.1.0"

# gymnasium.make("facevalue/…") works once the engine is imported
from engine.envs import register_envs  # noqa: E402

register_envs()
