from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.core.geometry import CameraModel, ground_point, person_position, project_ground

CAMERA = CameraModel(fx=525.0, fy=525.0, cx=320.0, cy=240.0, height_m=1.2, pitch_rad=math.radians(15))


def test_the_image_centre_meets_the_floor_where_the_pitch_says() -> None:
    x, y = ground_point(CAMERA, 320.0, 240.0)  # type: ignore[misc]
    assert x == pytest.approx(1.2 / math.tan(math.radians(15))) and y == pytest.approx(0.0, abs=1e-9)


def test_image_left_is_the_robots_left() -> None:
    _, y_left = ground_point(CAMERA, 100.0, 400.0)  # type: ignore[misc]
    _, y_right = ground_point(CAMERA, 540.0, 400.0)  # type: ignore[misc]
    assert y_left > 0 > y_right


def test_pixels_above_the_horizon_have_no_floor_point() -> None:
    level = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.0, pitch_rad=0.0)
    assert ground_point(level, 320.0, 100.0) is None and ground_point(level, 320.0, 240.0) is None


@given(st.floats(0.5, 15.0), st.floats(-5.0, 5.0))
def test_projecting_a_floor_point_and_back_is_the_identity(x: float, y: float) -> None:
    u, v = project_ground(CAMERA, x, y)
    back = ground_point(CAMERA, u, v)
    assert back is not None and back[0] == pytest.approx(x, abs=1e-6) and back[1] == pytest.approx(y, abs=1e-6)


def test_a_person_facing_the_camera_faces_back_at_the_robot() -> None:
    u, v = project_ground(CAMERA, 3.0, 0.0)
    position = person_position(CAMERA, (u - 20, v - 150, 40, 150), theta_deg=0.0)
    assert position is not None and position.range_m == pytest.approx(3.0, abs=1e-3)
    assert abs(abs(position.facing_yaw) - math.pi) < 1e-3  # facing −x, towards the robot


def test_a_person_facing_image_right_faces_the_robots_right() -> None:
    u, v = project_ground(CAMERA, 3.0, 0.0)
    position = person_position(CAMERA, (u - 20, v - 150, 40, 150), theta_deg=90.0)
    # Bearing person → camera is π; +90° counter-clockwise gives −π/2: towards −y, the robot's right.
    assert position is not None and position.facing_yaw == pytest.approx(-math.pi / 2, abs=1e-3)
