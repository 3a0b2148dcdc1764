"""The Foxglove messages of one frame's answer: the angle convention on the image and the floor,
and the frames' transforms (the labels' layout is the client's: tests/client/test_labels.py)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from facing.core.geometry import CameraModel
from facing.service.foxglove import scene
from facing.service.planning.planner import Pose2D
from tests.foxglove_client import decoded
from tests.stream_people import person


def rotate(q: Any, v: tuple[float, float, float]) -> np.ndarray:
    """``v`` turned by the unit quaternion ``q``."""
    w, x, y, z = q.w, q.x, q.y, q.z
    m = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    return m @ np.array(v)


def test_the_image_arrow_points_down_for_a_person_facing_the_camera_and_right_for_image_right() -> None:
    for theta, direction in ((0.0, (0, 1)), (90.0, (1, 0)), (180.0, (0, -1)), (270.0, (-1, 0))):
        annotations = decoded(scene.image_annotations(0.0, [person(theta=theta)], 480))
        start, end = annotations.points[1].points
        d = np.array([end.x - start.x, end.y - start.y])
        assert np.allclose(d / np.linalg.norm(d), direction, atol=1e-9), theta


def test_the_floor_arrow_is_where_the_person_is_in_the_map_and_faces_their_yaw() -> None:
    robot = Pose2D(1.0, 2.0, math.pi / 2)
    seen = person(theta=30.0, at=(4.0, 1.0))
    made = scene.person_entity(0.0, seen, robot, [])
    assert made is not None
    entity = decoded(made)
    assert entity and entity.frame_id == "map"
    arrow = entity.arrows[0].pose
    # Robot facing +y: 4 m forward is +y, 1 m left is −x.
    assert math.isclose(arrow.position.x, 0.0, abs_tol=1e-9) and math.isclose(arrow.position.y, 6.0)
    assert seen.seen.position is not None
    heading = rotate(arrow.orientation, (1.0, 0.0, 0.0))
    expected = seen.seen.position.facing_yaw + math.pi / 2
    assert np.allclose(heading[:2], (math.cos(expected), math.sin(expected)), atol=1e-9)
    without_robot = scene.person_entity(0.0, seen, None, [])
    assert without_robot is not None and decoded(without_robot).frame_id == "base_link"
    assert scene.person_entity(0.0, person(at=None), robot, []) is None


def test_a_camera_pitched_down_looks_down_and_its_optical_frame_looks_forward() -> None:
    camera = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.2, pitch_rad=0.3)
    tf = decoded(scene.transforms(0.0, None, camera)).transforms
    assert [(t.parent_frame_id, t.child_frame_id) for t in tf] == [("base_link", "camera"), ("camera", "camera_optical")]
    forward = rotate(tf[0].rotation, (1.0, 0.0, 0.0))
    assert forward[2] < 0 and math.isclose(math.asin(-forward[2]), 0.3)
    # The optical frame: z along the camera's x (forward), x along its −y (right), y along its −z (down).
    optical = tf[1].rotation
    assert np.allclose(rotate(optical, (0, 0, 1)), (1, 0, 0)) and np.allclose(rotate(optical, (1, 0, 0)), (0, -1, 0))
    assert np.allclose(rotate(optical, (0, 1, 0)), (0, 0, -1))
    assert len(decoded(scene.transforms(0.0, None, None)).transforms) == 0


def test_two_streams_hang_their_own_frames_under_the_one_map() -> None:
    camera = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.2, pitch_rad=0.3)
    robot = Pose2D(1.0, 2.0, 0.5)
    trees = []
    for name in ("stream-1", "stream-2"):
        frames = scene.Frames.of_stream(name)
        tf = decoded(scene.transforms(0.0, robot, camera, frames)).transforms
        trees.append([(t.parent_frame_id, t.child_frame_id) for t in tf])
        assert decoded(scene.calibration(0.0, camera, 640, 480, frames)).frame_id == f"{name}/camera_optical"
        assert decoded(scene.compressed_image(0.0, b"\xff\xd8\xff", "jpeg", frames)).frame_id == f"{name}/camera_optical"
    assert trees[0][0] == ("map", "stream-1/base_link") and trees[1][0] == ("map", "stream-2/base_link")
    # Below the map, no frame is a child in both trees: neither stream's transforms overwrite the other's.
    assert not {child for _, child in trees[0]} & {child for _, child in trees[1]}


def test_the_image_format_is_told_by_its_magic_bytes() -> None:
    assert scene.image_format(b"\xff\xd8\xff\xe0rest") == "jpeg"
    assert scene.image_format(b"\x89PNG\r\n\x1a\nrest") == "png"
    assert scene.image_format(b"RIFF....WEBP") is None
