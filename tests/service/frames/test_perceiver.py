"""The one perception path: what each piece the caller knows adds, on a real frame and the bundled model."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from facing.core.classifier import OrientationClassifier
from facing.core.geometry import CameraModel
from facing.service.config.settings import load_settings
from facing.service.frames.perceiver import Perceiver, Surroundings
from facing.service.perception.bundled import BUNDLED_MODEL
from facing.service.perception.detectors.hog import HogDetector
from facing.service.perception.pipeline import KnownBoxes, analyse_frame
from facing.service.planning.grid import OccupancyGrid
from facing.service.planning.planner import Pose2D
from tests.frames import frame_rgb, gt_boxes
from tests.geometry import angle_between, foot_on_floor, in_map

# PETS09's camera looks down from about 7 m; this model puts the val persons a few metres away.
CAMERA = CameraModel(fx=800.0, fy=800.0, cx=384.0, cy=288.0, height_m=7.0, pitch_rad=0.6)
ROBOT = Pose2D(1.0, -2.0, 0.3)


@pytest.fixture(scope="module")
def perceiver() -> Perceiver:
    settings = load_settings([])
    return Perceiver.configured(
        settings.landmarks, settings.planner.robot_radius_m, OrientationClassifier.load(BUNDLED_MODEL), HogDetector()
    )


def test_pixels_alone_give_people_and_orientations_as_the_pipeline_does(perceiver: Perceiver, video_path: Path) -> None:
    perception = perceiver.perceive(frame_rgb(), known=KnownBoxes(gt_boxes()))
    alone = analyse_frame(frame_rgb(), perceiver.classifier, perceiver.detector, KnownBoxes(gt_boxes()), perceiver.keypoint_kappa)
    assert [seen.person for seen in perception.persons] == alone.persons
    assert all(seen.position is None and seen.goal is None and seen.second_look is None for seen in perception.persons)
    assert (perception.width, perception.height) == (frame_rgb().shape[1], frame_rgb().shape[0])


def test_a_camera_adds_floor_positions_and_a_robot_pose_adds_goals(perceiver: Perceiver, video_path: Path) -> None:
    located = perceiver.perceive(frame_rgb(), Surroundings(camera=CAMERA), KnownBoxes(gt_boxes()))
    assert all(seen.position is not None and seen.in_map is None and seen.goal is None for seen in located.persons)
    planned = perceiver.perceive(frame_rgb(), Surroundings(camera=CAMERA, robot=ROBOT), KnownBoxes(gt_boxes()))
    camera = CAMERA.model_dump()
    robot = {"x": ROBOT.x, "y": ROBOT.y, "yaw": ROBOT.yaw}
    for seen in planned.persons:  # against the pinhole model and the robot's pose, worked out apart (tests/geometry.py)
        x, y = foot_on_floor(camera, seen.person.box)  # type: ignore[misc]
        assert seen.position is not None and (seen.position.x, seen.position.y) == pytest.approx((x, y), abs=1e-3)
        facing = math.atan2(-y, -x) + math.radians(seen.person.orientation.continuous_deg)  # orientation.md
        assert angle_between(seen.position.facing_yaw, facing) < 1e-3
        assert seen.in_map is not None and (seen.in_map.x, seen.in_map.y) == pytest.approx(in_map(robot, x, y), abs=1e-3)
        assert angle_between(seen.in_map.yaw, facing + ROBOT.yaw) < 1e-3
        assert seen.goal is not None  # open floor: a frontal place is always free
        to_person = math.atan2(seen.in_map.y - seen.goal.y, seen.in_map.x - seen.goal.x)
        assert math.hypot(seen.goal.x - seen.in_map.x, seen.goal.y - seen.in_map.y) == pytest.approx(seen.goal.ring_m)
        assert angle_between(seen.goal.yaw, to_person) < 1e-6  # the goal looks at the person
        assert seen.second_look is not None


def test_a_stored_map_is_planned_on(perceiver: Perceiver, video_path: Path) -> None:
    # A wall across the map 1 m beyond where everyone's goal would be on open floor: the goals keep clear of it.
    free = perceiver.perceive(frame_rgb(), Surroundings(CAMERA, ROBOT), KnownBoxes(gt_boxes()))
    cells = np.zeros((800, 800), dtype=np.int8)
    grid = OccupancyGrid(0.05, (-20.0, -20.0, 0.0), cells)
    on_map = perceiver.perceive(frame_rgb(), Surroundings(CAMERA, ROBOT, grid), KnownBoxes(gt_boxes()))
    assert [s.goal for s in on_map.persons] == [s.goal for s in free.persons]  # an empty map is open floor
    first = free.persons[0]
    assert first.goal is not None
    row = int((first.goal.y + 20.0) / 0.05)
    cells[max(row - 4, 0) : row + 5, :] = 100  # a wall through the first person's open-floor goal
    walled = perceiver.perceive(
        frame_rgb(), Surroundings(CAMERA, ROBOT, OccupancyGrid(0.05, (-20.0, -20.0, 0.0), cells)), KnownBoxes(gt_boxes())
    )
    moved = walled.persons[0].goal
    assert moved is None or abs(moved.y - first.goal.y) > 0.2  # the goal left the wall
