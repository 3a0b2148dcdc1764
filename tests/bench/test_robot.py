"""bench.robot: people found one to one, and the robot's camera frames (its section: tests/bench/test_render.py)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from facing.bench import robot
from facing.bench.eyelevel import Persons, default_dir, load_images, load_persons
from facing.core.geometry import ground_point
from facing.model import pets
from tests.frames import gt_boxes


def persons_of(images: list[str], boxes: list[list[float]]) -> Persons:
    n = len(images)
    return Persons(tuple(images), np.array(boxes, dtype=np.float64), np.zeros(n), np.zeros(n, dtype=np.int64), np.ones(n, dtype=bool))


def test_each_labelled_person_is_found_by_at_most_one_detection_and_only_in_their_image() -> None:
    persons = persons_of(["a", "a", "b"], [[0, 0, 10, 20], [100, 0, 10, 20], [0, 0, 10, 20]])
    detected = [np.array([[0, 0, 10, 20], [1, 0, 10, 20], [300, 0, 5, 5]], dtype=np.float64), np.zeros((0, 4))]
    pairs = robot.found_people(detected, persons, ["a", "b"])
    assert [t for _, t in pairs] == [0]  # the duplicate finds nobody else; image b's person is missed
    loose = np.array([[0, 0, 10, 20]], dtype=np.float64) + np.array([[6, 0, 0, 0]])  # IoU 0.25 < 0.3
    assert robot.found_people([loose, np.zeros((0, 4))], persons, ["a", "b"]) == []


def test_a_frame_is_letterboxed_to_the_robots_camera() -> None:
    tall = np.full((900, 300, 3), 200, dtype=np.uint8)
    jpeg = robot.letterboxed(tall)
    decoded = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (480, 640, 3)
    assert decoded[:, :200].max() < 20 and decoded[240, 320].min() > 180  # black sides, the picture in the middle


def test_the_pets_camera_puts_the_ground_truths_feet_where_their_world_positions_are() -> None:
    camera = robot.pets_camera()
    assert camera.height_m == pytest.approx(7.07, abs=0.01) and np.degrees(camera.pitch_rad) == pytest.approx(16.5, abs=0.1)
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    centre = pets.load_camera_centre(pets.default_data_dir() / "calibration_View_001.xml")
    ratios = []
    for row in np.flatnonzero(np.isfinite(gt.world_xy).all(axis=1))[::50]:
        x, y, w, h = gt.box[row]
        foot = ground_point(camera, x + w / 2, y + h)
        assert foot is not None  # every walker's feet are below the horizon
        ratios.append(np.hypot(*foot) / np.hypot(*(gt.world_xy[row] - centre[:2])))
    assert len(ratios) > 50 and np.median(ratios) == pytest.approx(1.0, abs=0.05) and np.percentile(np.abs(np.log(ratios)), 90) < 0.1


@pytest.mark.slow
def test_the_defaults_row_on_a_few_dev_images_and_pets_frames(video_path: Path) -> None:
    everyone = load_persons(default_dir())
    first = list(dict.fromkeys(everyone.image))[:4]
    persons = everyone.subset([i for i, name in enumerate(everyone.image) if name in first])
    images = load_images(default_dir(), persons.image)
    frames = pets.read_frames(pets.default_video_path(), {120, 128})
    row = robot.config_row(robot.PRESET_ROW, persons, images, frames, [gt_boxes(120), gt_boxes(128)])
    assert row["settings"] == robot.PRESET_ROW
    assert 0 < row["dev_recall"] <= 1 and 0 <= row["top1_of_found"] <= 1 and 0 <= row["pets_precision"] <= 1
    assert row["dev_ms_per_image_p50"] > 0 and row["pets_ms_per_frame"] > 0
