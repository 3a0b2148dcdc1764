"""bench.view_scenes: the scenes' geometry, checked on bodies whose boxes are known without anny."""

from __future__ import annotations

import math

import numpy as np
import pytest

from facing.bench.view_scenes import HEIGHT, WIDTH, camera_for, estimate_row, floor_point, scene_boxes
from facing.core.view import estimate_view


def pole(height_m: float = 1.7, radius_m: float = 0.05) -> np.ndarray:
    """A person-sized upright cylinder's vertices, feet on z = 0."""
    angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ring = np.c_[radius_m * np.cos(angles), radius_m * np.sin(angles)]
    return np.concatenate([np.c_[ring, np.zeros(16)], np.c_[ring, np.full(16, height_m)]]).astype(np.float32)


def test_a_level_camera_sees_poles_whose_line_gives_its_height_and_a_centred_horizon() -> None:
    fov = math.radians(55.0)
    camera = camera_for(3.0, fov, 0.0, 0.0)
    places = [np.array([x, y]) for x, y in ((-2.0, 8.0), (1.0, 12.0), (3.0, 18.0), (0.0, 25.0))]
    boxes = scene_boxes(camera, [pole()] * 4, places, [0.0] * 4)
    assert len(boxes) == 4
    found = estimate_view(boxes)
    assert found is not None and found.camera_height_m == pytest.approx(3.0, rel=0.03)  # a pole's width makes its box a little taller
    assert found.horizon_y == pytest.approx(HEIGHT / 2, abs=6.0)


def test_floor_points_are_seen_where_they_were_cast_and_bodies_outside_the_frame_are_left_out() -> None:
    rng = np.random.default_rng(1)
    fov, pitch = math.radians(50.0), math.atan2(6.0, 15.0)
    camera = camera_for(6.0, fov, pitch, 0.0)
    points = [p for p in (floor_point(rng, 6.0, fov, pitch) for _ in range(200)) if p is not None]
    assert len(points) > 50
    pixels = camera.project(np.c_[np.array(points), np.zeros(len(points))])
    assert np.all((pixels >= -1e-6) & (pixels <= [WIDTH + 1e-6, HEIGHT + 1e-6]))  # cast from a pixel of the frame, back to it
    behind = scene_boxes(camera, [pole()], [np.array([0.0, -5.0])], [0.0])
    aside = scene_boxes(camera, [pole()], [np.array([60.0, 10.0])], [0.0])
    assert len(behind) == 0 and len(aside) == 0


def test_a_row_counts_what_was_estimated_and_calls_elevated_by_the_truth() -> None:
    f = 500.0
    pitch = math.radians(20.0)
    horizon = HEIGHT / 2 - f * math.tan(pitch)  # exactly the true pitch's horizon
    row = estimate_row(4.0, [(pitch, f, 4.4, horizon), (pitch, f, 2.0, horizon), (pitch, f, None, None)])
    assert row["scenes"] == 3 and row["estimated"] == 2
    assert row["elevated called right"] == pytest.approx(1 / 3, abs=1e-3)  # 2.0 m and eye level miss a 4 m camera
    assert row["median pitch error (°)"] == 0.0 and row["median height (m)"] == 3.2
