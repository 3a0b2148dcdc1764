from __future__ import annotations

import numpy as np

from facing.service.perception.detectors.base import Detections
from facing.service.perception.strips import carried_over, detect_in_strip, overlap_for, strip


def test_strips_cover_the_frame_with_overlap() -> None:
    parts = [strip(640, k, 3, overlap=50.0) for k in range(3)]
    assert parts[0].x0 == 0 and parts[-1].x1 == 640
    for left, right in zip(parts, parts[1:]):
        assert left.x1 - right.x0 >= 100 and left.own1 == right.own0
    assert overlap_for(640, np.array([[0.0, 0.0, 90.0, 200.0]])) == 108.0  # wider than the widest person


class FixedDetector:
    """Finds the same boxes (in its input's pixels) in any image: enough to test the bookkeeping."""

    name = "fixed"
    cost_follows_area = True

    def __init__(self, boxes: list[list[float]]) -> None:
        from facing.core.boxes import BoxCalibration

        self.calibration = BoxCalibration()
        self.boxes = np.array(boxes, dtype=np.float64).reshape(-1, 4)

    def detect(self, image: np.ndarray) -> Detections:
        inside = self.boxes[:, 0] + self.boxes[:, 2] <= image.shape[1]
        return Detections(self.boxes[inside], np.ones(int(inside.sum())))


def test_boxes_come_back_in_frame_pixels_and_cut_ones_are_dropped() -> None:
    region = strip(600, 1, 3, overlap=40.0)  # searches columns 160–440
    detector = FixedDetector([[10.0, 5.0, 30.0, 80.0], [1.0, 5.0, 30.0, 80.0], [250.0, 5.0, 29.0, 80.0]])
    found = detect_in_strip(detector, np.zeros((100, 600, 3), dtype=np.uint8), region)
    # [1, …] touches the strip's left cut and is dropped; [250 + 29] reaches its right cut (280 = 440 − 160).
    assert found.boxes.tolist() == [[170.0, 5.0, 30.0, 80.0]]


def test_tracks_elsewhere_are_carried_over_unless_a_detection_covers_them() -> None:
    region = strip(600, 0, 2, overlap=60.0)  # answers for columns 0–300, searches 0–360
    predicted = np.array([[100.0, 0.0, 40.0, 80.0], [320.0, 0.0, 40.0, 80.0], [500.0, 0.0, 40.0, 80.0]])
    detected = np.array([[322.0, 0.0, 40.0, 80.0]])  # the one in the overlap was found again
    assert carried_over(region, predicted, detected).tolist() == [False, False, True]
