"""The live app's camera feed: its thread worker reads the face source and
posts each reading as a ``FaceUpdate``, which replaces a stale one still
queued (the app's handler keeps the newest and draws it)."""

from __future__ import annotations

from collections.abc import Callable

from textual.message import Message
from textual.worker import get_current_worker

from ..engine.sensor import face_source as fs
from ..engine.sensor.status import FaceStatus


class FaceUpdate(Message):
    """The newest reading from the camera worker; a newer one replaces it in the queue."""

    def __init__(self, reading: fs.FaceReading) -> None:
        super().__init__()
        self.reading = reading

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, FaceUpdate)


def read_camera(source: fs.FaceSource, post: Callable[[Message], object]) -> None:
    """The camera worker, in its thread: opens ``source``, hands each reading
    to ``post`` until the worker is cancelled, then closes it."""
    worker = get_current_worker()
    try:
        source.open()
        while not worker.is_cancelled:
            reading = source.read(timeout=0.5)
            if worker.is_cancelled:
                break
            post(FaceUpdate(reading))
    except Exception as error:  # a broken camera or tracker: say so, keep the session
        detail = f"camera stopped: {error}".splitlines()[0]
        post(FaceUpdate(fs.FaceReading(None, FaceStatus.ENDED, detail)))
    finally:
        source.close()
