"""The second look: re-expressing probabilities for another bearing, fusing sightings, and where to look from."""

from __future__ import annotations

import math

import numpy as np
import pytest

from facing.service.planning.grid import OCCUPIED, OccupancyGrid, line_of_sight, open_floor, robot_region
from facing.service.planning.planner import Pose2D
from facing.service.planning.second_look import Sighting, fuse_sightings, rotate_probabilities, second_viewpoint


def one_hot(k: int) -> np.ndarray:
    p = np.zeros(8)
    p[k] = 1.0
    return p


def test_rotating_by_a_class_moves_every_class_on_by_one_and_keeps_the_sum() -> None:
    p = np.array([0.5, 0.2, 0.1, 0.05, 0.05, 0.04, 0.03, 0.03])
    assert rotate_probabilities(p, 45.0) == pytest.approx(np.roll(p, 1))
    assert rotate_probabilities(p, -90.0) == pytest.approx(np.roll(p, -2))
    assert rotate_probabilities(p, 0.0) == pytest.approx(p)
    half = rotate_probabilities(one_hot(0), 22.5)
    assert half[0] == pytest.approx(0.5) and half[1] == pytest.approx(0.5) and half.sum() == pytest.approx(1.0)


def test_two_views_of_one_facing_agree_after_rotation() -> None:
    # A person at the origin facing +x: from (2, 0) the camera sees their front (θ = 0); from
    # (0, −2), the bearing −90°, it sees θ = ψ − β = 90° (class 2, facing image right; orientation.md).
    front = Sighting((2.0, 0.0), (0.0, 0.0), one_hot(0))
    side = Sighting((0.0, -2.0), (0.0, 0.0), one_hot(2))
    assert rotate_probabilities(front.probabilities, math.degrees(front.bearing - side.bearing)) == pytest.approx(one_hot(2))
    (x, y), facing, fused = fuse_sightings([front, side])
    assert (x, y) == (0.0, 0.0) and facing == pytest.approx(0.0, abs=1e-9) and int(np.argmax(fused)) == 2


def test_a_second_look_settles_a_first_that_took_the_front_for_a_back() -> None:
    # The person faces +x. The first camera, in front, leans to "back" (0.6 class 4 against 0.4
    # class 0); the second, 45° round, sees class 7 (front, a quarter off) more than class 3.
    first = Sighting((2.0, 0.0), (0.05, 0.0), np.array([0.4, 0, 0, 0, 0.6, 0, 0, 0]))
    second = Sighting((math.sqrt(2), math.sqrt(2)), (-0.05, 0.1), np.array([0, 0, 0, 0.3, 0, 0, 0, 0.7]))
    (x, y), facing, _ = fuse_sightings([first, second])
    assert abs(math.degrees(facing)) < 22.5
    assert (x, y) == pytest.approx((0.0, 0.05))
    # Alone, the first would have sent the robot behind the person.
    _, alone, _ = fuse_sightings([first])
    assert abs(math.degrees(alone)) > 90


def test_contradicting_sightings_fall_back_on_the_last() -> None:
    (_, _), facing, fused = fuse_sightings([Sighting((2.0, 0.0), (0.0, 0.0), one_hot(0)), Sighting((2.0, 0.0), (0.0, 0.0), one_hot(4))])
    assert fused == pytest.approx(one_hot(4)) and abs(math.degrees(facing)) == pytest.approx(180.0)
    with pytest.raises(ValueError):
        fuse_sightings([])


def test_the_second_viewpoint_keeps_the_range_turns_round_the_person_and_faces_them() -> None:
    grid = open_floor([(0.0, 0.0), (3.0, 0.0)])
    robot = Pose2D(3.0, 0.0, math.pi)
    look = second_viewpoint(grid, (0.0, 0.0), robot, 0.3)
    assert look is not None
    assert math.hypot(look.x, look.y) == pytest.approx(3.0)
    assert math.degrees(math.atan2(look.y, look.x)) == pytest.approx(45.0)
    assert math.atan2(-look.y, -look.x) == pytest.approx(look.yaw)


def test_on_open_floor_with_no_map_the_first_turn_is_the_second_look() -> None:
    robot = Pose2D(15.0, 0.0, math.pi)
    look = second_viewpoint(None, (0.0, 0.0), robot, 0.3)
    mapped = second_viewpoint(open_floor([(0.0, 0.0), (15.0, 0.0)], margin_m=16.0), (0.0, 0.0), robot, 0.3)
    assert look is not None and mapped is not None
    assert (look.x, look.y, look.yaw) == pytest.approx((mapped.x, mapped.y, mapped.yaw))


def test_a_wall_on_one_side_sends_the_second_look_to_the_other() -> None:
    cells = np.zeros((120, 120), dtype=np.int8)
    cells[75:80, :] = OCCUPIED  # a wall along y = 1.75–2.0 m (origin −3, −3; 5 cm cells)
    grid = OccupancyGrid(0.05, (-3.0, -3.0, 0.0), cells)
    look = second_viewpoint(grid, (0.0, 0.0), Pose2D(2.5, 0.0, math.pi), 0.3)
    assert look is not None and look.y < 0
    assert line_of_sight(grid, grid.blocked(), (look.x, look.y), (0.0, 0.0))


def test_in_a_corridor_there_is_no_second_look() -> None:
    cells = np.full((40, 200), OCCUPIED, dtype=np.int8)
    cells[16:24, :] = 0  # a corridor 40 cm wide along x
    grid = OccupancyGrid(0.05, (-5.0, -1.0, 0.0), cells)
    assert robot_region(grid, *grid.to_cell(3.0, 0.0), 0.15) > 0  # the robot can drive, just not round the person
    assert second_viewpoint(grid, (0.0, 0.0), Pose2D(3.0, 0.0, math.pi), 0.15) is None
