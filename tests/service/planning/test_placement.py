"""A person placed: floor position, map pose, goal and second look, against numbers worked by hand
from the pinhole model and the conventions of docs/orientation.md (never from the functions under test)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.core.geometry import CameraModel
from facing.service.planning.placement import place
from facing.service.planning.planner import Pose2D

LEVEL = CameraModel(fx=100.0, fy=100.0, cx=50.0, cy=50.0, height_m=1.0, pitch_rad=0.0)
RADIUS = 0.3


def test_a_foot_point_below_the_principal_point_lies_straight_ahead() -> None:
    # Foot (50, 100): the ray (0, 0.5, 1) in the camera drops 0.5 m a metre, so from 1 m up it meets the floor 2 m ahead.
    placed = place((40.0, 20.0, 20.0, 80.0), 0.0, LEVEL, None, None, RADIUS)
    assert placed.position is not None
    assert (placed.position.x, placed.position.y, placed.position.range_m) == pytest.approx((2.0, 0.0, 2.0))
    # θ = 0 faces the camera: from (2, 0) toward the robot's origin, −x, yaw π.
    assert abs(placed.position.facing_yaw) == pytest.approx(math.pi, abs=1e-4)
    assert placed.in_map is None and placed.goal is None  # no robot pose: no map, no goal


def test_image_right_is_the_robots_right_and_theta_turns_counter_clockwise() -> None:
    # Foot (150, 100): 1 m right of the axis for each metre ahead, at 2 m ahead: (2, −2) (REP-103: y left).
    placed = place((140.0, 20.0, 20.0, 80.0), 0.0, LEVEL, None, None, RADIUS)
    assert placed.position is not None
    assert (placed.position.x, placed.position.y, placed.position.range_m) == pytest.approx((2.0, -2.0, 2 * math.sqrt(2)), abs=1e-3)
    assert placed.position.facing_yaw == pytest.approx(3 * math.pi / 4, abs=1e-4)  # toward the camera, atan2(2, −2)
    turned = place((140.0, 20.0, 20.0, 80.0), 90.0, LEVEL, None, None, RADIUS)  # facing image-right: 90° counter-clockwise of that
    assert turned.position is not None and turned.position.facing_yaw == pytest.approx(-3 * math.pi / 4, abs=1e-4)


def test_a_camera_pitched_down_meets_the_floor_nearer() -> None:
    # Pitched 45° down from 2 m up, the optical axis (foot at the principal point) meets the floor 2 m ahead.
    pitched = CameraModel(fx=100.0, fy=100.0, cx=50.0, cy=50.0, height_m=2.0, pitch_rad=math.pi / 4)
    placed = place((40.0, 0.0, 20.0, 50.0), 0.0, pitched, None, None, RADIUS)
    assert placed.position is not None and (placed.position.x, placed.position.y) == pytest.approx((2.0, 0.0), abs=1e-3)
    assert place((40.0, 0.0, 20.0, 10.0), 0.0, LEVEL, None, None, RADIUS).position is None  # a foot above the horizon


def test_the_robots_pose_turns_the_person_into_the_map() -> None:
    # Robot at (1, −2) facing +y (yaw π/2): its forward is the map's +y, its left the map's −x. The
    # person 2 m ahead and 2 m right of it stands at (1 + 2, −2 + 2) = (3, 0) in the map.
    robot = Pose2D(1.0, -2.0, math.pi / 2)
    placed = place((140.0, 20.0, 20.0, 80.0), 0.0, LEVEL, robot, None, RADIUS)
    assert placed.in_map is not None
    assert (placed.in_map.x, placed.in_map.y) == pytest.approx((3.0, 0.0), abs=1e-3)
    # Facing the robot: from (3, 0) toward (1, −2), atan2(−2, −2) = −3π/4.
    facing = math.atan2(math.sin(placed.in_map.yaw), math.cos(placed.in_map.yaw))
    assert facing == pytest.approx(-3 * math.pi / 4, abs=1e-3)


def test_on_open_floor_the_goal_is_in_front_of_the_person_looking_at_them() -> None:
    # The planner's own example (docs/planner.md): a person at (2, 0) in the map facing +x, the robot
    # at the origin: the goal is 1 m in front of them, at (3, 0), looking back at them (yaw π).
    # Here the camera puts them 2 m ahead with their back to it (θ = 180°), so they face +x.
    placed = place((40.0, 20.0, 20.0, 80.0), 180.0, LEVEL, Pose2D(0.0, 0.0, 0.0), None, RADIUS)
    assert placed.in_map is not None and placed.goal is not None
    assert (placed.goal.x, placed.goal.y) == pytest.approx((3.0, 0.0), abs=1e-6)
    assert abs(placed.goal.yaw) == pytest.approx(math.pi, abs=1e-5) and placed.goal.observed_class == 0
    # The second look: at the robot's range from the person (2 m), 45° round them, looking at them:
    # (2 − 2 cos 45°, −2 sin 45°) facing 45°, as the planner's page shows it.
    look = placed.second_look
    assert look is not None and (look.x, look.y, look.yaw) == pytest.approx((2 - math.sqrt(2), -math.sqrt(2), math.pi / 4), abs=1e-4)


def test_a_sure_answer_gets_its_goal_and_no_second_look() -> None:
    sure = place((40.0, 20.0, 20.0, 80.0), 180.0, LEVEL, Pose2D(0.0, 0.0, 0.0), None, RADIUS, unsure=False)
    unsure = place((40.0, 20.0, 20.0, 80.0), 180.0, LEVEL, Pose2D(0.0, 0.0, 0.0), None, RADIUS, unsure=True)
    assert sure.goal == unsure.goal and sure.goal is not None
    assert sure.second_look is None and unsure.second_look is not None


def test_someone_beyond_what_an_open_floor_reaches_is_placed_with_no_goal() -> None:
    """A foot point a hair under the horizon puts a person kilometres away: once a 500 (and an
    internal error in a stream, found by the stream's state-machine test with a Haar detection)."""
    far = place((40.0, 0.0, 20.0, 50.05), 0.0, LEVEL, Pose2D(0.0, 0.0, 0.0), None, RADIUS)  # the ray drops 0.5 mm a metre
    assert far.position is not None and far.position.x == pytest.approx(2000.0, rel=1e-3)
    assert far.in_map is not None and far.goal is None and far.second_look is None


@settings(max_examples=300, deadline=None)
@given(
    u=st.floats(-2000, 2000),
    # Where the foot point lies below the horizon's row, in pixels: a hair under it (kilometres away) to far under it.
    below_horizon=st.floats(1e-4, 5) | st.floats(5, 3000),
    size=st.tuples(st.floats(1, 4000), st.floats(1, 4000)),
    theta=st.floats(0, 360, exclude_max=True),
    height=st.floats(0.1, 50),
    pitch=st.floats(-1.4, 1.4),
    robot=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.floats(-10, 10)),
)
def test_any_person_seen_below_the_horizon_is_placed_without_an_error(
    u: float,
    below_horizon: float,
    size: tuple[float, float],
    theta: float,
    height: float,
    pitch: float,
    robot: tuple[float, float, float],
) -> None:
    camera = CameraModel(fx=500.0, fy=500.0, cx=320.0, cy=240.0, height_m=height, pitch_rad=pitch)
    horizon_v = camera.cy - camera.fy * math.tan(pitch)  # the row of the level ray
    w, h = size
    placed = place((u - w / 2, horizon_v + below_horizon - h, w, h), theta, camera, Pose2D(*robot), None, RADIUS)
    assert placed.position is not None and placed.in_map is not None
    if placed.goal is not None:
        assert math.hypot(placed.goal.x - placed.in_map.x, placed.goal.y - placed.in_map.y) == pytest.approx(placed.goal.ring_m, abs=1e-6)
