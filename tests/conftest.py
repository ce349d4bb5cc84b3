"""Set-up the whole suite shares."""

from __future__ import annotations

import compileall
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config) -> None:
    """Compiles the package's own modules once, before the workers start.

    Most of the suite's time is Python processes starting: pytest's workers,
    the ``facevalue`` subprocesses the command-line tests run, and their
    process pools. Where PYTHONDONTWRITEBYTECODE is set (as on the CI
    machine), none of them writes the bytecode it compiles, so every one of
    them compiled the package's ~23,000 lines again: some 0.3 s of CPU a
    process, of about 1 s for a short pilot. Written here once, ahead of
    them, each reads it (the flag stops writing, not reading), and an edited
    file is still compiled afresh (the cache records its source's mtime and
    size). The files go to ``__pycache__`` beside the sources, which git
    ignores and which tests/test_layout.py leaves out of the wheel it checks."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    for top in ("facevalue", "engine", "tui"):
        compileall.compile_dir(ROOT / top, quiet=1)
