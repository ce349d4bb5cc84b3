"""The machine a benchmark ran on, as its JSON's ``machine`` says it."""

from __future__ import annotations

import os
import platform


def machine() -> dict:
    """The processor, its cores and the Python: what each benchmark adds its own to."""
    return {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
            "python": platform.python_version()}
