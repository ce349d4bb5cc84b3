"""facevalue: teach a machine with your face.

Installed, the code is ``facevalue.engine`` (headless, pure: the task,
features, learners and the step loop) and ``facevalue.tui`` (the app and the
command line); ``python -m facevalue`` is the ``facevalue`` command.
``import facevalue.engine.envs`` registers the Gymnasium ids ``facevalue/…``.
Importing this package loads nothing else: ``facevalue --help`` stays instant.
"""

__version__ = "0.1.0"

import os

# The engine's matrices are small (at most 136 × 136): a second BLAS thread
# only spins, and on a busy machine (or beside a second pilot worker) it
# burned a third of a face session's CPU time. Read by numpy's OpenBLAS when
# it loads, so it holds for whatever imports this package before numpy; a
# value already set is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
del os
