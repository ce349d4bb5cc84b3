"""Draws docs/figures/rendered-face.png: the simulated webcam's frames for two
users (one per photo), neutral and annoyed, with the points each was rendered
from (green) and the points MediaPipe found in it (red).

    python docs/examples/rendered_face.py [OUT.png]
"""

from __future__ import annotations

import sys

import cv2
import numpy as np

from facevalue.engine.sensor.simulated import SimulatedWebcam, camera_seed, renderer_for
from facevalue.engine.sensor.tracker import Landmarker
from facevalue.engine.world.populations import make_user
from facevalue.engine.world.users.user import FacePose


def panel(image: np.ndarray, truth: np.ndarray, found: np.ndarray | None, label: str) -> np.ndarray:
    centre = truth.mean(axis=0)
    x0, y0 = (centre - 75).astype(int)
    crop = cv2.resize(image[y0:y0 + 150, x0:x0 + 150], (240, 240), interpolation=cv2.INTER_CUBIC)
    for points, colour in ((truth, (0, 200, 0)), (found, (0, 0, 255))):
        if points is not None:
            for x, y in (points - (x0, y0)) * 1.6:
                cv2.circle(crop, (round(x), round(y)), 2, colour, -1, cv2.LINE_AA)
    cv2.putText(crop, label, (6, 232), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return crop


def main(out: str = "docs/figures/rendered-face.png") -> None:
    panels = []
    with Landmarker() as landmarker:
        for index in (0, 1):
            user = make_user("default", index, 0)
            webcam = SimulatedWebcam(renderer_for(user, camera_seed("default", index, 0), index), landmarker)
            centre = np.asarray(user.config.centre)
            annoyed = user.neutral + 0.08 * user._annoyed
            for name, face in (("neutral", user.neutral), ("annoyed", annoyed)):
                user.pose = FacePose(face, centre, 1.0, 0.0)
                for _ in range(3):  # the tracker settles on a held face
                    found = webcam(user)
                image = webcam.renderer.render(face)
                truth = webcam.renderer.points(face, centre)
                panels.append(panel(image, truth, found, f"{webcam.renderer.photo_name}, {name}"))
    cv2.imwrite(out, np.hstack(panels), [cv2.IMWRITE_PNG_COMPRESSION, 9])


if __name__ == "__main__":
    main(*sys.argv[1:])
