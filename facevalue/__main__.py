"""``python -m facevalue``: the ``facevalue`` command."""

import sys

from tui.cli import main

sys.exit(main())
