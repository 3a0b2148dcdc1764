"""The Foxglove frames and calibration of a camera posed off the base frame's origin, with a lens."""

from __future__ import annotations

import math

import numpy as np

from facing.core.geometry import CameraModel, ground_point
from facing.service.foxglove import scene
from tests.foxglove_client import decoded
from tests.service.foxglove.test_scene import rotate


def test_a_yawed_rolled_offset_camera_is_where_and_how_its_model_says() -> None:
    camera = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.2, pitch_rad=0.3, roll_rad=0.1, yaw_rad=math.pi / 2, x_m=0.4, y_m=-0.2)
    base_to_camera, camera_to_optical = decoded(scene.transforms(0.0, None, camera)).transforms
    assert (base_to_camera.translation.x, base_to_camera.translation.y, base_to_camera.translation.z) == (0.4, -0.2, 1.2)
    # the optical axis (z) of base ← camera ← optical meets the floor where the model's principal point does
    axis = rotate(base_to_camera.rotation, tuple(rotate(camera_to_optical.rotation, (0.0, 0.0, 1.0))))
    t = 1.2 / -axis[2]
    assert np.allclose([0.4 + t * axis[0], -0.2 + t * axis[1]], ground_point(camera, 320.0, 240.0), atol=1e-9)  # type: ignore[arg-type]


def test_the_calibration_carries_the_lens() -> None:
    plain = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.2)
    assert decoded(scene.calibration(0.0, plain, 640, 480)).D == [0.0] * 5
    four = decoded(scene.calibration(0.0, plain.model_copy(update={"distortion": [-0.2, 0.05, 0.001, 0.002]}), 640, 480))
    assert (four.distortion_model, list(four.D)) == ("plumb_bob", [-0.2, 0.05, 0.001, 0.002, 0.0])
    eight = decoded(scene.calibration(0.0, plain.model_copy(update={"distortion": [0.1] * 8}), 640, 480))
    assert eight.distortion_model == "rational_polynomial" and list(eight.D) == [0.1] * 8
