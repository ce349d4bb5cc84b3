"""facevalue's engine: the task, features, learners and the step loop.

Pure Python + numpy: nothing here imports ``textual`` or ``facevalue.tui``,
so the pilot runner, the benchmarks and any other front end can use it
headless. Importing the package itself loads nothing (the command line reads
its registries without numpy); ``import facevalue.engine.envs`` registers the
Gymnasium ids.
"""

from .. import __version__  # noqa: F401
