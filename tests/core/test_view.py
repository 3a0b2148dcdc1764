"""facing.core.view: the camera's height from people's boxes, where they can say it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from facing.core.view import MAX_CAMERA_HEIGHT_M, PERSON_HEIGHT_M, ViewEvidence, estimate_view


def people(camera_height_m: float, distances_m: list[float], pitch_rad: float = 0.0, f: float = 800.0, cy: float = 288.0) -> np.ndarray:
    """Boxes of 1.7 m people standing at these distances, seen by a pinhole camera this high, pitched down by ``pitch_rad``."""
    boxes = []

    def row(height_m: float, d: float) -> float:
        below = math.atan2(camera_height_m - height_m, d) - pitch_rad  # below the optical axis
        return cy + f * math.tan(below)

    for k, d in enumerate(distances_m):
        top, foot = row(PERSON_HEIGHT_M, d), row(0.0, d)
        boxes.append([100.0 + 60 * k, top, 0.4 * (foot - top), foot - top])
    return np.array(boxes)


def test_a_level_camera_s_height_and_horizon_come_back_exactly() -> None:
    found = estimate_view(people(7.0, [10.0, 14.0, 20.0, 30.0]))
    assert found is not None and found.camera_height_m == pytest.approx(7.0, rel=1e-3)
    assert found.horizon_y == pytest.approx(288.0, abs=0.2) and found.people == 4 and found.r2 > 0.999


@pytest.mark.parametrize("height_m", [1.2, 3.0, 7.0])
def test_a_pitched_camera_s_height_comes_back_on_its_side_of_2_5_m(height_m: float) -> None:
    """Pitched 17° down (PETS's is 16.5°), people 1.5 to 4.5 camera heights away (and at least 3 m):
    the line bends with the tilt, so the height is within a third, and on the right side of 2.5 m."""
    distances = [max(3.0, height_m * k) for k in (1.5, 2.0, 3.0, 4.5)]
    found = estimate_view(people(height_m, distances, pitch_rad=0.3))
    assert found is not None and found.camera_height_m == pytest.approx(height_m, rel=1 / 3)
    assert (found.camera_height_m >= 2.5) == (height_m >= 2.5)


def test_the_people_must_be_enough_spread_in_depth_and_on_a_line() -> None:
    assert estimate_view(people(7.0, [10.0, 20.0])) is None  # two people
    assert estimate_view(people(7.0, [10.0, 10.05, 10.1])) is None  # one depth: their feet on one row
    boxes = people(7.0, [10.0, 14.0, 20.0, 30.0])
    boxes[:, 3] = boxes[::-1, 3]  # the far people tallest: no floor does that
    boxes[:, 1] = people(7.0, [10.0, 14.0, 20.0, 30.0])[:, 1] + people(7.0, [10.0, 14.0, 20.0, 30.0])[:, 3] - boxes[:, 3]
    assert estimate_view(boxes) is None
    assert estimate_view(np.zeros((0, 4))) is None and estimate_view([[0, 0, 10, float("nan")]] * 3) is None


def test_a_row_of_people_at_one_size_says_nothing_of_the_height() -> None:
    boxes = people(7.0, [10.0, 14.0, 20.0])
    boxes[:, 3] = 100.0  # all one size though their feet differ: a slope of 0, a camera at infinity
    boxes[:, 3] += np.array([0.0, 0.5, 1.0])
    found = estimate_view(boxes)
    assert found is None or found.camera_height_m <= MAX_CAMERA_HEIGHT_M


def test_one_person_walking_in_depth_says_over_frames_what_no_frame_can() -> None:
    """V3: each frame has one person, whom no frame alone can place; the window's line can."""
    evidence = ViewEvidence(frames=40)
    for d in np.linspace(10.0, 30.0, 30):
        frame = people(7.0, [float(d)])
        assert estimate_view(frame) is None
        evidence.add(frame, (768, 576))
    found = estimate_view(evidence.boxes((768, 576)))
    assert found is not None and found.camera_height_m == pytest.approx(7.0, rel=1e-3) and found.people == 30


def test_the_window_is_bounded_and_starts_afresh_for_another_frame_size() -> None:
    evidence = ViewEvidence(frames=5)
    for d in range(10, 20):
        evidence.add(people(7.0, [float(d), float(d) + 1]), (768, 576))
    assert evidence.frames == 5 and len(evidence.boxes((768, 576))) == 10
    assert len(evidence.boxes((640, 480))) == 0  # another size: what was seen does not apply
    evidence.add(people(7.0, [12.0]), (640, 480))
    assert evidence.frames == 1 and len(evidence.boxes((640, 480))) == 1
    evidence.add(np.zeros((0, 4)), (640, 480))  # a frame with nobody still counts as a frame
    assert evidence.frames == 2
    with pytest.raises(ValueError, match="at least one frame"):
        ViewEvidence(frames=0)
