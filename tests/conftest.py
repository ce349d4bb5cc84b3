"""Set-up the whole suite shares: bytecode compiled once, not by every process.

Where PYTHONDONTWRITEBYTECODE is set (as on the CI machine) no Python process
of the suite writes the bytecode it compiles, so every one compiled the same
sources again: each of pytest's workers its ~90 test modules (pytest's
assertion rewriting: 4 of the 8 s a worker took to collect), and each of the
~250 processes the suite starts (the workers, the ``facevalue`` subprocesses
of the command-line tests, their pools) the package's ~23,000 lines (0.3 s of
CPU of about 1 s for a short pilot). The flag stops writing, not reading: the
bytecode written here once is read by all of them, and a source edited since
is compiled afresh (the cache holds its mtime and size). It goes to
``__pycache__`` beside the sources, which git ignores and which
tests/test_layout.py leaves out of the wheel it checks."""

from __future__ import annotations

import compileall
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config) -> None:
    """The package's modules, compiled in the controller before the workers start."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    for top in ("facevalue", "engine", "tui"):
        compileall.compile_dir(ROOT / top, quiet=1)


@pytest.hookimpl(hookwrapper=True)
def pytest_collection(session):
    """The test modules, as pytest rewrites their asserts: kept while collecting
    (when they are imported), the flag as it was for the tests themselves."""
    before = sys.dont_write_bytecode
    sys.dont_write_bytecode = False
    try:
        yield
    finally:
        sys.dont_write_bytecode = before
