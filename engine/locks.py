"""An exclusive lock on a file, for a folder or a participant one process
holds at a time: ``flock``, which the kernel releases however the process
ends, so a killed run leaves no stale lock."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


def take_lock(path: Path | str) -> tuple[int | None, bytes]:
    """``(fd, b"")`` with ``path`` locked by this process (created 0600 if
    need be), or ``(None, what its holder wrote there)`` when another
    process holds it. The file locked is the one at the path: a holder that
    unlinked it as this process opened it leaves the lock to the next file."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                held = os.pread(fd, 500, 0)
            except OSError:
                held = b""
            os.close(fd)
            return None, held
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd, b""
        os.close(fd)
