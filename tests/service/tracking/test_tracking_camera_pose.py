"""A walker seen by a camera mounted off the base frame's origin: θ from walking is measured from
the direction to the camera, not to the origin (orientation.md), and the camera's yaw only moves
where in the image the walker is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from facing.core.geometry import CameraModel, project_ground
from facing.service.tracking.tracking import Tracker, walking_theta_deg


def test_walking_theta_is_measured_from_the_direction_to_the_cameras_floor_point() -> None:
    # At (3, 2) with the camera at (1, 2): the camera is straight behind (−x). Walking +y (the robot's
    # left) shows the camera their left side: θ = 270°. From the origin the bearing would be atan2(−2, −3).
    assert walking_theta_deg((0.0, 1.0), (3.0, 2.0), (1.0, 2.0)) == pytest.approx(270.0)
    assert walking_theta_deg((-1.0, 0.0), (3.0, 2.0), (1.0, 2.0)) == pytest.approx(0.0)  # walking at the camera
    assert walking_theta_deg((0.0, 1.0), (3.0, 2.0)) == pytest.approx(90.0 - math.degrees(math.atan2(-2.0, -3.0)))


def test_a_tracked_walker_ahead_of_an_offset_yawed_camera_walks_image_right() -> None:
    # The camera at (3, 2), yawed 90° left: a walker 6 m ahead of it, from (2.2, 8) to (3.8, 8), walks
    # to the camera's right (+x in the base frame): image-right, θ = 90° + atan(0.8 / 6) ≈ 97.6° at the
    # end, where the camera sees them a little to its right. Measured from the origin it would be ≈ 115°.
    camera = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.2, pitch_rad=0.2, yaw_rad=math.pi / 2, x_m=3.0, y_m=2.0)
    tracker = Tracker()
    answer = None
    for step in range(15):
        t = step / 7
        u, v = project_ground(camera, 2.2 + 0.8 * t, 8.0)
        answer = tracker.update(np.array([[u - 20, v - 100, 40.0, 100.0]]), np.array([90.0]), t, camera)[0]
    assert answer is not None and answer.speed_unit == "m/s" and answer.speed == pytest.approx(0.8, rel=0.1)
    expected = 90.0 + math.degrees(math.atan(0.8 / 6.0))
    assert answer.walking_deg is not None and answer.walking_deg == pytest.approx(expected, abs=0.5)
    assert walking_theta_deg((1.0, 0.0), (3.8, 8.0)) - expected > 15.0  # what the origin's bearing would have said
