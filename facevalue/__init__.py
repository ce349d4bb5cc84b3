"""facevalue: ``python -m facevalue`` is the ``facevalue`` command.

The code lives in ``engine`` (headless, pure) and ``tui`` (the app and the
command line); importing this registers the Gymnasium ids, as importing
``engine`` does.
"""

from engine import __version__  # noqa: F401  (and registers facevalue/… with Gymnasium)
