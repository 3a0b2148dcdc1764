"""The one perception path: what each piece the caller knows adds, on a real frame and the bundled model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.core.classifier import OrientationClassifier
from facing.core.geometry import CameraModel, person_position
from facing.service.config.settings import load_settings
from facing.service.frames.perceiver import Perceiver, Surroundings
from facing.service.perception.bundled import BUNDLED_MODEL
from facing.service.perception.detectors.hog import HogDetector
from facing.service.perception.pipeline import KnownBoxes, analyse_frame
from facing.service.planning.grid import OccupancyGrid, open_floor
from facing.service.planning.planner import Pose2D, person_in_map, plan
from facing.service.planning.second_look import second_viewpoint
from tests.frames import frame_rgb, gt_boxes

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
    assert planned.persons and any(seen.goal is not None for seen in planned.persons)
    for seen in planned.persons:
        position = person_position(CAMERA, seen.person.box, seen.person.orientation.continuous_deg)
        assert seen.position == position and position is not None
        target = person_in_map(ROBOT, position.x, position.y, position.facing_yaw)
        assert seen.in_map == target
        assert seen.goal == plan(target, ROBOT, open_floor([(target.x, target.y), (ROBOT.x, ROBOT.y)]), perceiver.robot_radius_m).goal
        assert seen.second_look == second_viewpoint(None, (target.x, target.y), ROBOT, perceiver.robot_radius_m)


def test_a_stored_map_is_planned_on(perceiver: Perceiver, video_path: Path) -> None:
    grid = OccupancyGrid(0.05, (-20.0, -20.0, 0.0), np.zeros((800, 800), dtype=np.int8))
    planned = perceiver.perceive(frame_rgb(), Surroundings(CAMERA, ROBOT, grid), KnownBoxes(gt_boxes()))
    for seen in planned.persons:
        assert seen.in_map is not None
        assert seen.goal == plan(seen.in_map, ROBOT, grid, perceiver.robot_radius_m).goal
        assert seen.second_look == second_viewpoint(grid, (seen.in_map.x, seen.in_map.y), ROBOT, perceiver.robot_radius_m)
