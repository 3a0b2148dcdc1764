"""Overlays on a frame: boxes, orientation arrows, track ids, angles, keypoints and latency (OpenCV, BGR)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.client.labels import LabelBox, place_labels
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
LABEL_FONT, LABEL_SCALE = cv2.FONT_HERSHEY_SIMPLEX, 0.4
COLOURS = [(66, 135, 245), (245, 130, 48), (60, 180, 75), (230, 25, 75), (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60)]


def arrow_vector(theta_deg: float) -> tuple[float, float]:
    """Image direction (x right, y down) of θ drawn as if the floor were seen from above with the
    camera at the bottom: 0° (facing the camera) points down, 90° (facing image-right) right."""
    theta = math.radians(theta_deg)
    return math.sin(theta), math.cos(theta)


def label_text(person: Person) -> str:
    """Track id, the drawn θ and the class, as the live page writes them (OpenCV's fonts have no °)."""
    track = f"#{person.track_id} " if person.track_id is not None else ""
    return f"{track}{person.best_deg:.0f} c{person.orientation.class_}"


def place_person_labels(persons: Sequence[Person], image_height: int) -> list[LabelBox]:
    """Where each person's label goes on the frame, by the one layout (``labels.place_labels``)
    and OpenCV's own text sizes, so that neighbours' labels never print over each other."""
    sizes = [cv2.getTextSize(label_text(p), LABEL_FONT, LABEL_SCALE, 1) for p in persons]
    line = max((height + baseline for (_, height), baseline in sizes), default=0) + 4
    return place_labels([p.box for p in persons], [width + 4 for (width, _), _ in sizes], image_height, line)


def draw_persons(frame: NDArray[np.uint8], persons: Sequence[Person], latency_ms: float | None = None) -> NDArray[np.uint8]:
    """A copy of ``frame`` (BGR) with every person drawn."""
    out = frame.copy()
    colours = [COLOURS[(p.track_id if p.track_id is not None else i) % len(COLOURS)] for i, p in enumerate(persons)]
    for person, colour in zip(persons, colours):
        x, y, w, h = (int(round(v)) for v in person.box)
        cv2.rectangle(out, (x, y), (x + w, y + h), colour, 2)
        if person.keypoints:
            draw_skeleton(out, person.keypoints, colour)
        theta = person.best_deg
        dx, dy = arrow_vector(theta)
        centre = (x + w // 2, y + h // 3)
        length = max(12, int(0.6 * w + 8))
        cv2.arrowedLine(out, centre, (int(centre[0] + length * dx), int(centre[1] + length * dy)), colour, 2, tipLength=0.35)
    # The labels last, each on its own row: no box or arrow is drawn over one.
    for person, colour, where in zip(persons, colours, place_person_labels(persons, frame.shape[0])):
        corner = (int(where.x), int(where.y - where.height + 2))
        cv2.rectangle(out, corner, (int(where.x + where.width), int(where.y + 2)), (0, 0, 0), -1)  # the page's dark backing
        cv2.putText(out, label_text(person), (int(where.x) + 2, int(where.y) - 2), LABEL_FONT, LABEL_SCALE, colour, 1, cv2.LINE_AA)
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
