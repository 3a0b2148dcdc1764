from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from facing.core.geometry import (
    CameraModel,
    bearing_to_camera,
    camera_model_from_pose,
    camera_rotation,
    ground_point,
    person_position,
    pixel_ray,
    project_ground,
)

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


# The camera's full pose (roll, yaw, offset), its lens distortion, and a tf pose turned into a model.
# Numbers worked by hand: a ray leaves the camera centre (x_m, y_m, height_m) and meets z = 0.

OPTICAL_IN_LEVEL = Rotation.from_quat([-0.5, 0.5, -0.5, 0.5])  # ROS camera_link ← camera_optical_frame (x, y, z, w)


def model(**pose: Any) -> CameraModel:
    return CameraModel(fx=500.0, fy=500.0, cx=320.0, cy=240.0, **{"height_m": 1.0, **pose})


def test_a_camera_yawed_left_sees_its_principal_point_on_its_left() -> None:
    # 1 m up at (0.5, 0), yawed 90° left, pitched down 0.5: the axis drops 1 m over d = 1 / tan 0.5 along +y.
    camera = model(x_m=0.5, pitch_rad=0.5, yaw_rad=math.pi / 2)
    x, y = ground_point(camera, 320.0, 240.0)  # type: ignore[misc]
    assert x == pytest.approx(0.5, abs=1e-12) and y == pytest.approx(1.0 / math.tan(0.5), abs=1e-12)
    # image-right is now the robot's forward: a pixel right of the centre lands ahead of x = 0.5
    assert ground_point(camera, 420.0, 240.0)[0] > 0.5  # type: ignore[index]
    assert project_ground(camera, 0.5, 1.0 / math.tan(0.5)) == pytest.approx((320.0, 240.0), abs=1e-9)


def test_a_positive_roll_puts_the_images_right_side_down() -> None:
    # One focal length right of the centre is 45° off the axis: with the right side down it looks 45° down.
    assert pixel_ray(model(roll_rad=math.pi / 2), 820.0, 240.0) == pytest.approx([1.0, 0.0, -1.0], abs=1e-12)
    assert pixel_ray(model(roll_rad=-math.pi / 2), 820.0, 240.0) == pytest.approx([1.0, 0.0, 1.0], abs=1e-12)
    # So 1 m up, that pixel meets the floor 1 m straight ahead.
    assert ground_point(model(roll_rad=math.pi / 2), 820.0, 240.0) == pytest.approx((1.0, 0.0), abs=1e-12)
    # Image-down is now level, to the robot's left (a head rolled right-ear-down points its chin left): no floor.
    assert pixel_ray(model(roll_rad=math.pi / 2), 320.0, 740.0) == pytest.approx([1.0, 1.0, 0.0], abs=1e-12)
    assert ground_point(model(roll_rad=math.pi / 2), 320.0, 740.0) is None
    assert pixel_ray(model(roll_rad=math.pi / 2), 320.0, -260.0) == pytest.approx([1.0, -1.0, 0.0], abs=1e-12)


def test_an_offset_camera_measures_from_the_base_frames_origin_and_bearings_from_itself() -> None:
    camera = model(x_m=1.0, y_m=2.0, pitch_rad=math.atan(1.0 / 3.0))  # its axis meets the floor 3 m ahead of it
    x, y = ground_point(camera, 320.0, 240.0)  # type: ignore[misc]
    assert (x, y) == pytest.approx((4.0, 2.0), abs=1e-12)
    position = person_position(camera, (300.0, 40.0, 40.0, 200.0), theta_deg=0.0)  # foot point at the principal point
    # Facing the camera, at (4, 2) with the camera at (1, 2): facing −x. From the origin it would be atan2(−2, −4).
    assert position is not None and position.range_m == pytest.approx(math.hypot(4.0, 2.0), abs=1e-3)
    assert abs(position.facing_yaw) == pytest.approx(math.pi, abs=1e-4)
    assert abs(bearing_to_camera(camera, 4.0, 2.0)) == pytest.approx(math.pi)
    assert bearing_to_camera(camera, 1.0, 5.0) == pytest.approx(-math.pi / 2)  # 3 m left of the camera: it is to the right
    turned = person_position(camera, (300.0, 40.0, 40.0, 200.0), theta_deg=90.0)  # faces image-right: the robot's right
    assert turned is not None and turned.facing_yaw == pytest.approx(-math.pi / 2, abs=1e-4)


def test_the_general_rotation_agrees_with_the_pitch_only_one_at_the_defaults() -> None:
    # A yaw of 1e-15 takes the Rz · Ry · Rx path: the same floor points, to rounding.
    for u, v in [(320.0, 400.0), (10.0, 470.0), (630.0, 300.0)]:
        plain, general = ground_point(CAMERA, u, v), ground_point(CAMERA.model_copy(update={"yaw_rad": 1e-15}), u, v)
        assert plain is not None and general == pytest.approx(plain, abs=1e-12)


def test_a_known_distortion_moves_a_floor_point_by_the_hand_computed_amount() -> None:
    # Level camera 1 m up; floor point (2, −1) is at ideal (x', y') = (0.5, 0.5), r² = 0.5. With
    # k1 = −0.2 and p1 = 0.01: x'' = 0.5·0.9 + 2·0.01·0.25 = 0.455, y'' = 0.5·0.9 + 0.01·(0.5 + 2·0.25) = 0.46,
    # pixel (320 + 500·0.455, 240 + 500·0.46) = (547.5, 470).
    camera = model(distortion=[-0.2, 0.0, 0.01, 0.0])
    assert project_ground(camera, 2.0, -1.0) == pytest.approx((547.5, 470.0), abs=1e-9)
    assert ground_point(camera, 547.5, 470.0) == pytest.approx((2.0, -1.0), abs=1e-9)
    # Read as undistorted, that pixel is at (0.455, 0.46): 1 / 0.46 ahead, 0.455 / 0.46 to the right.
    assert ground_point(model(), 547.5, 470.0) == pytest.approx((1.0 / 0.46, -0.455 / 0.46), abs=1e-12)
    # An all-zero distortion is none at all, exactly.
    assert ground_point(model(distortion=[0.0] * 5), 547.5, 470.0) == ground_point(model(), 547.5, 470.0)


@pytest.mark.parametrize(
    "coefficients", [[-0.28, 0.07, 0.0008, -0.0011], [-0.3, 0.1, 0.001, -0.002, -0.02], [0.4, -0.1, 0.0, 0.001, 0.01, 0.7, -0.2, 0.05]]
)
def test_a_corner_pixels_ray_is_cv2s_undistorted_point(coefficients: list[float]) -> None:
    camera = model(distortion=coefficients)
    matrix = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    ideal = cv2.undistortPointsIter(
        np.array([[[630.0, 470.0]]]),
        matrix,
        np.array(coefficients),
        np.eye(3),
        np.eye(3),
        (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-12),
    )[0, 0]
    # level camera: the ray is (1, −x', −y')
    assert pixel_ray(camera, 630.0, 470.0) == pytest.approx([1.0, -ideal[0], -ideal[1]], abs=1e-9)
    assert abs(ideal[0] - 310.0 / 500.0) > 0.01  # the distortion does move it


def test_a_pixel_beyond_where_the_lens_model_folds_back_has_no_floor_point() -> None:
    # r(1 − 0.3 r² − 0.05 r⁴) peaks at r ≈ 0.93 with r_d ≈ 0.655: the corner, r_d = 0.8, has no ideal point.
    camera = model(pitch_rad=1.0, distortion=[-0.3, -0.05, 0.0, 0.0])
    assert ground_point(camera, 0.0, 0.0) is None
    assert ground_point(camera, 100.0, 100.0) is not None  # r_d = 0.52: it has one


@pytest.mark.parametrize("length", [1, 2, 3, 6, 7, 9, 14])
def test_a_distortion_of_another_length_is_refused_and_says_which_lengths_are_taken(length: int) -> None:
    with pytest.raises(ValidationError, match="0, 4, 5 or 8 coefficients"):
        model(distortion=[0.0] * length)


@pytest.mark.parametrize(
    "pose",
    [
        {"distortion": [math.nan, 0.0, 0.0, 0.0]},
        {"roll_rad": 3.2},
        {"yaw_rad": -math.inf},
        {"yaw_rad": math.nan},
        {"x_m": 50.5},
        {"y_m": -51.0},
        {"x_m": math.nan},
    ],
)
def test_poses_out_of_bounds_are_refused(pose: dict[str, Any]) -> None:
    with pytest.raises(ValidationError):
        model(**pose)


def optical_pose(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> NDArray[np.float64]:
    """base ← camera_optical_frame for a camera_link turned by ZYX (yaw, pitch, roll) from the base frame."""
    return np.asarray((Rotation.from_euler("ZYX", [yaw, pitch, roll]) * OPTICAL_IN_LEVEL).as_matrix())


def test_the_typical_ros_mount_is_a_level_camera_straight_ahead() -> None:
    camera = camera_model_from_pose(500.0, 500.0, 320.0, 240.0, OPTICAL_IN_LEVEL.as_matrix(), [0.0, 0.0, 1.2])
    assert (camera.pitch_rad, camera.roll_rad, camera.yaw_rad) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert (camera.height_m, camera.x_m, camera.y_m, camera.distortion) == (1.2, 0.0, 0.0, [])


def test_a_mount_pitched_down_and_offset_reads_back_its_pitch_and_offset() -> None:
    # base_footprint → camera_link: translation (0.3, −0.1, 1.2), rotation about +y by 0.2 (tips forward down).
    down = Rotation.from_euler("y", 0.2) * OPTICAL_IN_LEVEL
    camera = camera_model_from_pose(500.0, 500.0, 320.0, 240.0, down.as_matrix(), [0.3, -0.1, 1.2], (-0.1, 0.01, 0.0, 0.0))
    assert (camera.pitch_rad, camera.roll_rad, camera.yaw_rad) == pytest.approx((0.2, 0.0, 0.0), abs=1e-12)
    assert (camera.height_m, camera.x_m, camera.y_m, camera.distortion) == (1.2, 0.3, -0.1, [-0.1, 0.01, 0.0, 0.0])
    assert ground_point(camera, 320.0, 240.0) == pytest.approx((0.3 + 1.2 / math.tan(0.2), -0.1), abs=1e-9)


@given(
    st.floats(-math.pi, math.pi),
    st.floats(-1.5, 1.5),
    st.floats(-math.pi, math.pi),
    st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.1, 5)),
    st.tuples(st.floats(-600, 1200), st.floats(-400, 900)),
)
def test_a_pose_from_tf_sees_the_floor_where_the_tf_ray_meets_it(
    yaw: float, pitch: float, roll: float, translation: tuple[float, float, float], pixel: tuple[float, float]
) -> None:
    rotation = optical_pose(yaw, pitch, roll)
    camera = camera_model_from_pose(500.0, 400.0, 320.0, 240.0, rotation, translation)
    # The tf's own ray: optical direction ((u − cx) / fx, (v − cy) / fy, 1) turned into the base frame.
    ray = rotation @ np.array([(pixel[0] - 320.0) / 500.0, (pixel[1] - 240.0) / 400.0, 1.0])
    seen = ground_point(camera, *pixel)
    if ray[2] > -1e-6:
        assert seen is None or ray[2] < 1e-6
        return
    t = translation[2] / -ray[2]
    assert seen == pytest.approx((translation[0] + t * ray[0], translation[1] + t * ray[1]), rel=1e-6, abs=1e-6)


def test_a_pose_at_or_below_the_floor_or_not_a_rotation_is_refused() -> None:
    level = OPTICAL_IN_LEVEL.as_matrix()
    for height in (0.0, -0.5):
        with pytest.raises(ValueError, match="at or below the floor"):
            camera_model_from_pose(500.0, 500.0, 320.0, 240.0, level, [0.0, 0.0, height])
    with pytest.raises(ValueError, match="not a rotation"):
        camera_model_from_pose(500.0, 500.0, 320.0, 240.0, 2 * level, [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="not a rotation"):
        camera_model_from_pose(500.0, 500.0, 320.0, 240.0, -level, [0.0, 0.0, 1.0])  # a reflection
    with pytest.raises(ValueError, match="3 × 3"):
        camera_model_from_pose(500.0, 500.0, 320.0, 240.0, np.eye(2), [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="0, 4, 5 or 8"):
        camera_model_from_pose(500.0, 500.0, 320.0, 240.0, level, [0.0, 0.0, 1.0], (0.1,))


def test_a_camera_tipped_back_past_straight_up_is_the_same_rotation_yawed_and_rolled_by_pi() -> None:
    camera = camera_model_from_pose(500.0, 500.0, 320.0, 240.0, optical_pose(pitch=-2.0), [0.0, 0.0, 1.0])
    assert -math.pi / 2 <= camera.pitch_rad <= math.pi / 2
    assert np.allclose(camera_rotation(camera), Rotation.from_euler("y", -2.0).as_matrix(), atol=1e-12)
    straight_down = camera_model_from_pose(500.0, 500.0, 320.0, 240.0, optical_pose(yaw=0.7, pitch=math.pi / 2), [0.0, 0.0, 1.0])
    assert straight_down.pitch_rad == pytest.approx(math.pi / 2) and ground_point(straight_down, 320.0, 240.0) == pytest.approx(
        (0.0, 0.0), abs=1e-9
    )


DISTORTIONS = st.one_of(
    st.just([]),
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.05, 0.05), st.floats(-0.003, 0.003), st.floats(-0.003, 0.003)).map(list),
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.05, 0.05), st.floats(-0.003, 0.003), st.floats(-0.003, 0.003), st.floats(-0.02, 0.02)).map(
        list
    ),
    st.tuples(*[st.floats(-0.05, 0.05)] * 2, *[st.floats(-0.003, 0.003)] * 2, *[st.floats(-0.02, 0.02)] * 4).map(list),
)
POSES = st.fixed_dictionaries(
    {
        "height_m": st.floats(0.3, 10.0),
        "pitch_rad": st.floats(0.15, 1.4),
        "roll_rad": st.floats(-0.4, 0.4),
        "yaw_rad": st.floats(-math.pi, math.pi),
        "x_m": st.floats(-5.0, 5.0),
        "y_m": st.floats(-5.0, 5.0),
        "distortion": DISTORTIONS,
    }
)


@given(POSES, st.floats(0.0, 640.0), st.floats(0.0, 480.0))
def test_a_pixel_to_the_floor_and_back_is_the_identity_for_any_pose_and_lens(pose: dict[str, Any], u: float, v: float) -> None:
    camera = model(**pose)
    floor = ground_point(camera, u, v)
    if floor is None or pixel_ray(camera, u, v)[2] > -0.05:  # at the horizon a pixel's floor point is kilometres off
        return
    assert project_ground(camera, *floor) == pytest.approx((u, v), abs=1e-6)


@given(POSES, st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_a_floor_point_to_its_pixel_and_back_is_the_identity_for_any_pose_and_lens(pose: dict[str, Any], a: float, b: float) -> None:
    camera = model(**pose)
    # A floor point in view: the ideal ray (a, b) from the image centre's neighbourhood, where it meets the floor.
    ray = pixel_ray(camera.model_copy(update={"distortion": []}), 320.0 + 500.0 * a, 240.0 + 500.0 * b)
    if ray[2] > -0.05:
        return
    t = camera.height_m / -ray[2]
    x, y = camera.x_m + t * ray[0], camera.y_m + t * ray[1]
    back = ground_point(camera, *project_ground(camera, x, y))
    assert back is not None and back == pytest.approx((x, y), rel=1e-6, abs=1e-6)


def test_a_pitch_only_camera_is_written_back_as_before_and_a_posed_one_whole() -> None:
    plain = CameraModel(fx=500.0, fy=500.0, cx=320.0, cy=240.0, height_m=1.2, pitch_rad=0.1)
    assert plain.model_dump_json() == '{"fx":500.0,"fy":500.0,"cx":320.0,"cy":240.0,"height_m":1.2,"pitch_rad":0.1}'
    posed = plain.model_copy(update={"yaw_rad": 0.5, "x_m": 0.3, "distortion": [0.1, 0.0, 0.0, 0.0]})
    assert CameraModel.model_validate_json(posed.model_dump_json()) == posed
