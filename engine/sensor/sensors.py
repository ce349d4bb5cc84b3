"""How a face reaches the agent: the registry of sensors.

The command line's ``--sensor`` choices and help, the pilot, the app, the
schema test and the pilot's view read ``SENSORS``; the camera each builds
for a simulated user is ``simulated.session_camera``. Cheap to import (no
numpy).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Sensor:
    name: str
    #: One line for ``--help``.
    help: str
    #: What a pilot's title adds for it ("" for the plain landmarks).
    label: str
    #: Whether ``facevalue run`` offers it (the app shows a live camera path).
    in_app: bool


SENSORS: dict[str, Sensor] = {s.name: s for s in (
    Sensor("landmarks", "the simulated user's points as they are (fast; the default)", "", in_app=True),
    Sensor("tracker", "its face rendered as a webcam image of a real face and read by MediaPipe, as a "
           "person's would be (about 6 times slower)", "; faces read by MediaPipe from rendered images",
           in_app=True),
    Sensor("tracker-model", "its points as the tracker would report them, measured by 'bench sensor' (fast)",
           "; faces as the tracker model reports them", in_app=False),
)}


def check_sensor(name: str) -> str:
    if name not in SENSORS:
        raise ValueError(f"unknown sensor {name!r}: expected one of {', '.join(SENSORS)}")
    return name
