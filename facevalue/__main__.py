"""``python -m facevalue``: the ``facevalue`` command."""

import sys

from facevalue.tui.cli import main

sys.exit(main())
