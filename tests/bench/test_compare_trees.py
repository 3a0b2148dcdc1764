"""compare_trees sends what it says: PETS frames, or the dev set's three-person images as a robot's 640 × 480 JPEGs."""

from __future__ import annotations

import cv2
import numpy as np

from facing.bench.compare_trees import SIZE, frames_of


def test_three_person_images_are_the_robot_routes_jpegs() -> None:
    jpegs = frames_of("three-person")
    assert len(jpegs) >= 10
    for jpeg in jpegs:
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        assert (image.shape[1], image.shape[0]) == SIZE
