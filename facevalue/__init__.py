"""facevalue: teach a machine with your face.

Installed, the code is ``facevalue.engine`` (headless, pure: the task,
features, learners and the step loop) and ``facevalue.tui`` (the app and the
command line); ``python -m facevalue`` is the ``facevalue`` command.
``import facevalue.engine.envs`` registers the Gymnasium ids ``facevalue/…``.
Importing this package loads nothing else: ``facevalue --help`` stays instant.
"""

__version__ = "0.1.0"
