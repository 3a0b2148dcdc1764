"""The angle convention of shared/docs/orientation.md, as properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.core import orientation as o

angles = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)
classes = st.integers(min_value=0, max_value=7)
unit_yaw = st.floats(min_value=0, max_value=2 * np.pi, allow_nan=False)


@given(angles)
def test_mirroring_an_angle_twice_is_the_identity(theta: float) -> None:
    twice = o.mirror_angle(o.mirror_angle(theta))
    assert abs(float(o.circular_difference_deg(twice, theta))) < 1e-9


@given(classes)
def test_mirroring_a_class_twice_is_the_identity(k: int) -> None:
    assert int(o.mirror_class(o.mirror_class(k))) == k


@given(angles)
def test_mirroring_the_angle_mirrors_its_class(theta: float) -> None:
    # Exactly on a class boundary the half-open intervals make the mirror land one class over.
    if abs((float(o.wrap_deg(theta)) - 22.5) % 45.0) < 1e-6:
        return
    assert int(o.angle_to_class(o.mirror_angle(theta))) == int(o.mirror_class(o.angle_to_class(theta)))


@given(classes)
def test_class_of_a_class_centre_is_that_class(k: int) -> None:
    assert int(o.angle_to_class(o.class_to_angle(k))) == k


@given(classes, st.floats(min_value=-22.5, max_value=22.49, allow_nan=False))
def test_a_class_covers_its_half_open_interval(k: int, offset: float) -> None:
    assert int(o.angle_to_class(45.0 * k + offset)) == k


def test_class_boundaries_are_half_open() -> None:
    assert int(o.angle_to_class(22.5)) == 1
    assert int(o.angle_to_class(-22.5)) == 0
    assert int(o.angle_to_class(337.5)) == 0
    assert int(o.angle_to_class(337.49)) == 7


def test_mirror_maps_right_side_to_left_side() -> None:
    assert float(o.mirror_angle(90.0)) == 270.0
    assert int(o.mirror_class(2)) == 6
    assert int(o.mirror_class(0)) == 0 and int(o.mirror_class(4)) == 4


@given(angles, angles)
def test_circular_difference_is_the_short_way_round(a: float, b: float) -> None:
    d = float(o.circular_difference_deg(a, b))
    assert -180.0 <= d < 180.0
    assert abs(float(o.circular_difference_deg(b + d, a))) < 1e-6


@given(angles, st.floats(min_value=0.0, max_value=170.0))
def test_circular_mean_of_a_symmetric_pair_is_the_middle(centre: float, spread: float) -> None:
    mean = o.circular_mean_deg([centre - spread / 2, centre + spread / 2])
    assert abs(float(o.circular_difference_deg(mean, centre))) < 1e-6


def test_continuous_angle_from_one_hot_probabilities_is_the_class_centre() -> None:
    probabilities = np.eye(8)
    np.testing.assert_allclose(o.angle_from_probabilities(probabilities), o.class_centres_deg(), atol=1e-9)


def test_continuous_angle_between_two_equal_neighbours_is_their_boundary() -> None:
    p = np.zeros(8)
    p[7] = p[0] = 0.5
    assert abs(float(o.circular_difference_deg(o.angle_from_probabilities(p), 337.5))) < 1e-9


def skeleton_in_optical_frame(facing_optical: np.ndarray, depth: float = 5.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Neck and hips of an upright person ``depth`` metres in front of an optical camera."""
    up = np.array([0.0, -1.0, 0.0])  # optical y points down
    facing = facing_optical / np.linalg.norm(facing_optical)
    right = np.cross(facing, up)  # a person's right hand, for a right-handed body
    neck = np.array([0.0, -0.5, depth])
    hips_centre = neck - 0.55 * up
    return neck, hips_centre + 0.15 * right, hips_centre - 0.15 * right


def test_a_skeleton_facing_image_right_gives_90_degrees() -> None:
    neck, right_hip, left_hip = skeleton_in_optical_frame(np.array([1.0, 0.0, 0.0]))
    to_z_up = o.optical_to_z_up
    theta = o.theta_from_joints(to_z_up(neck), to_z_up(right_hip), to_z_up(left_hip), to_z_up(np.zeros(3)))
    assert abs(float(o.circular_difference_deg(theta, 90.0))) < 1e-6


@given(unit_yaw)
def test_skeletons_at_any_facing_give_the_angle_they_were_built_with(yaw: float) -> None:
    # In the optical frame a person facing the camera faces −z; θ turns counter-clockwise
    # seen from above, which in the optical frame (y down) is from −z towards +x.
    facing = np.array([np.sin(yaw), 0.0, -np.cos(yaw)])
    neck, right_hip, left_hip = skeleton_in_optical_frame(facing, depth=4.0)
    to_z_up = o.optical_to_z_up
    theta = o.theta_from_joints(to_z_up(neck), to_z_up(right_hip), to_z_up(left_hip), to_z_up(np.zeros(3)))
    assert abs(float(o.circular_difference_deg(theta, np.rad2deg(yaw)))) < 1e-6


def test_a_skeleton_facing_the_camera_gives_0_and_its_back_gives_180() -> None:
    to_z_up = o.optical_to_z_up
    for facing, expected in ((np.array([0.0, 0.0, -1.0]), 0.0), (np.array([0.0, 0.0, 1.0]), 180.0)):
        neck, rh, lh = skeleton_in_optical_frame(facing)
        theta = o.theta_from_joints(to_z_up(neck), to_z_up(rh), to_z_up(lh), to_z_up(np.zeros(3)))
        assert abs(float(o.circular_difference_deg(theta, expected))) < 1e-6


@given(st.floats(min_value=-40.0, max_value=40.0), st.floats(min_value=3.0, max_value=20.0), st.floats(min_value=0.3, max_value=3.0))
def test_walking_across_the_view_to_the_right_gives_about_90_degrees(bearing_deg: float, distance: float, speed: float) -> None:
    # Camera at the origin of a z-up frame looking along +x: image-right is −y.
    bearing = np.deg2rad(bearing_deg)
    person = distance * np.array([np.cos(bearing), np.sin(bearing)])
    theta = o.theta_from_walking(person, np.array([0.0, -speed]), np.zeros(2))
    # Exactly 90° on the optical axis; off-axis the angle to the camera ray shifts by the bearing.
    assert abs(float(o.circular_difference_deg(theta, 90.0 - bearing_deg))) < 1e-6
    assert int(o.angle_to_class(theta)) in (1, 2, 3)


def test_walking_towards_the_camera_gives_0_degrees() -> None:
    assert abs(float(o.circular_difference_deg(o.theta_from_walking([5.0, 0.0], [-1.0, 0.0], [0.0, 0.0]), 0.0))) < 1e-9


def test_optical_to_z_up() -> None:
    np.testing.assert_allclose(o.optical_to_z_up([1.0, 2.0, 3.0]), [3.0, -1.0, -2.0])


def shoulders_only(left: tuple[float, float, float], right: tuple[float, float, float]) -> np.ndarray:
    """33 BlazePose world landmarks (optical frame: x right, y down, z away), all zero but the shoulders."""
    world = np.zeros((33, 3))
    world[list(o.BLAZEPOSE_SHOULDERS)] = [left, right]
    return world


@pytest.mark.parametrize(
    ("left", "right", "expected"),
    [
        ((0.2, -0.5, 0.0), (-0.2, -0.5, 0.0), 0.0),  # facing the camera: their left shoulder at +x
        ((0.0, -0.5, 0.2), (0.0, -0.5, -0.2), 90.0),  # facing image-right: their left shoulder away
        ((-0.2, -0.5, 0.0), (0.2, -0.5, 0.0), 180.0),  # back to the camera
        ((0.0, -0.5, -0.2), (0.0, -0.5, 0.2), 270.0),  # facing image-left
    ],
)
def test_the_shoulder_line_gives_the_torso_theta(
    left: tuple[float, float, float], right: tuple[float, float, float], expected: float
) -> None:
    theta = o.shoulder_theta(shoulders_only(left, right))
    assert theta is not None and 0.0 <= theta < 360.0
    assert abs(float(o.circular_difference_deg(theta, expected))) < 1e-6


def test_coincident_shoulders_give_no_theta() -> None:
    assert o.shoulder_theta(shoulders_only((0.1, -0.5, 0.3), (0.1, -0.5, 0.3))) is None
    assert o.shoulder_theta(shoulders_only((0.0, -0.6, 0.0), (0.0, -0.4, 0.0))) is None  # one above the other: no ground-plane line


def test_pooling_weighs_each_route_and_keeps_out_what_either_rules_out() -> None:
    a = np.array([0.7, 0.2, 0.1, 0, 0, 0, 0, 0])
    b = np.array([0.1, 0.8, 0.1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(o.pooled_probabilities(a, b, 0.0), a / a.sum(), atol=1e-6)
    np.testing.assert_allclose(o.pooled_probabilities(a, b, 1.0), b / b.sum(), atol=1e-6)
    half = o.pooled_probabilities(a, b, 0.5)
    assert half.sum() == pytest.approx(1.0) and np.argmax(half) == 1  # √(0.2·0.8) > √(0.7·0.1)
    assert half[3:].max() < 1e-6
    assert np.argmax(o.pooled_probabilities(a, b, 0.25)) == 0
    with pytest.raises(ValueError, match="within 0…1"):
        o.pooled_probabilities(a, b, 1.5)
