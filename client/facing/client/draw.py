"""Overlays on a frame: boxes, orientation arrows, track ids, angles, keypoints and latency (OpenCV, BGR)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.client.results import Person

# The limbs drawn between keypoints (COCO names), where both ends are sure enough.
BONES = [
    ("left_shoulder", "right_shoulder"),
    ("left_hip", "right_hip"),
    *[
        (f"{side}_{a}", f"{side}_{b}")
        for side in ("left", "right")
        for a, b in [("shoulder", "elbow"), ("elbow", "wrist"), ("shoulder", "hip"), ("hip", "knee"), ("knee", "ankle")]
    ],
]
MIN_KEYPOINT_SCORE = 0.3
COLOURS = [(66, 135, 245), (245, 130, 48), (60, 180, 75), (230, 25, 75), (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60)]


def arrow_vector(theta_deg: float) -> tuple[float, float]:
    """Image direction (x right, y down) of θ drawn as if the floor were seen from above with the
    camera at the bottom: 0° (facing the camera) points down, 90° (facing image-right) right."""
    theta = math.radians(theta_deg)
    return math.sin(theta), math.cos(theta)


def draw_persons(frame: NDArray[np.uint8], persons: Sequence[Person], latency_ms: float | None = None) -> NDArray[np.uint8]:
    """A copy of ``frame`` (BGR) with every person drawn."""
    out = frame.copy()
    for index, person in enumerate(persons):
        colour = COLOURS[(person.track_id if person.track_id is not None else index) % len(COLOURS)]
        x, y, w, h = (int(round(v)) for v in person.box)
        cv2.rectangle(out, (x, y), (x + w, y + h), colour, 2)
        if person.keypoints:
            draw_skeleton(out, person.keypoints, colour)
        theta = person.best_deg
        dx, dy = arrow_vector(theta)
        centre = (x + w // 2, y + h // 3)
        length = max(12, int(0.6 * w + 8))
        cv2.arrowedLine(out, centre, (int(centre[0] + length * dx), int(centre[1] + length * dy)), colour, 2, tipLength=0.35)
        label = f"{'#' + str(person.track_id) + ' ' if person.track_id is not None else ''}{theta:.0f}° c{person.orientation.class_}"
        cv2.putText(out, label.replace("°", ""), (x, max(12, y - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    if latency_ms is not None:
        cv2.putText(out, f"{latency_ms:.0f} ms", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
    return out


def draw_skeleton(out: NDArray[np.uint8], keypoints: dict[str, tuple[float, float, float]], colour: tuple[int, int, int]) -> None:
    """Bones between sure keypoints, in place; the person's left side a lighter shade, so a
    viewer can tell a front from a back."""
    lighter = tuple(min(255, c + 90) for c in colour)
    for a, b in BONES:
        if a in keypoints and b in keypoints and min(keypoints[a][2], keypoints[b][2]) >= MIN_KEYPOINT_SCORE:
            shade = lighter if a.startswith("left") and b.startswith("left") else colour
            start, end = (
                (int(round(keypoints[a][0])), int(round(keypoints[a][1]))),
                (int(round(keypoints[b][0])), int(round(keypoints[b][1]))),
            )
            cv2.line(out, start, end, shade, 1, cv2.LINE_AA)
