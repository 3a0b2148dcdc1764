"""The Foxglove messages of one frame's answer: the angle convention on the image and the floor,
the frames' transforms, and labels that never print over each other."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from facing.core.geometry import CameraModel
from facing.service.serving import foxglove_scene as scene
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.schemas import TrackedPersonOut
from tests.foxglove_client import decoded


def person(
    track_id: int = 3, theta: float = 0.0, box: tuple[float, ...] = (100, 50, 40, 120), at: tuple[float, float] | None = (4.0, 1.0)
) -> TrackedPersonOut:
    angle = {"continuous_deg": theta, "class": round(theta / 45) % 8}
    fields: dict[str, Any] = {
        "box": list(box),
        "score": 0.9,
        "orientation": {
            "class": angle["class"],
            "class_centre_deg": 45.0 * angle["class"],
            "continuous_deg": theta,
            "probabilities": [0.125] * 8,
            "sources": ["net"],
        },
        "position": None
        if at is None
        else {"x": at[0], "y": at[1], "range_m": math.hypot(*at), "facing_yaw": math.atan2(-at[1], -at[0]) + math.radians(theta)},
        "track_id": track_id,
        "smoothed": angle,
        "walking": None,
        "fused": angle,
        "still_s": 0.0,
    }
    return TrackedPersonOut.model_validate(fields)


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
    robot = RobotPoseIn(x=1.0, y=2.0, yaw=math.pi / 2)
    seen = person(theta=30.0, at=(4.0, 1.0))
    made = scene.person_entity(0.0, seen, robot, [])
    assert made is not None
    entity = decoded(made)
    assert entity and entity.frame_id == "map"
    arrow = entity.arrows[0].pose
    # Robot facing +y: 4 m forward is +y, 1 m left is −x.
    assert math.isclose(arrow.position.x, 0.0, abs_tol=1e-9) and math.isclose(arrow.position.y, 6.0)
    assert seen.position is not None
    heading = rotate(arrow.orientation, (1.0, 0.0, 0.0))
    expected = seen.position.facing_yaw + math.pi / 2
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
    robot = RobotPoseIn(x=1.0, y=2.0, yaw=0.5)
    trees = []
    for name in ("stream-1", "stream-2"):
        frames = scene.Frames.of_stream(name)
        tf = decoded(scene.transforms(0.0, robot, camera, frames)).transforms
        trees.append([(t.parent_frame_id, t.child_frame_id) for t in tf])
        assert decoded(scene.calibration(0.0, camera, 640, 480, frames)).frame_id == f"{name}/camera_optical"
        assert decoded(scene.compressed_image(0.0, b"\xff\xd8\xff", "jpeg", frames)).frame_id == f"{name}/camera_optical"
        assert frames.named("map") == "map" and frames.named("base_link") == f"{name}/base_link"
    assert trees[0][0] == ("map", "stream-1/base_link") and trees[1][0] == ("map", "stream-2/base_link")
    # Below the map, no frame is a child in both trees: neither stream's transforms overwrite the other's.
    assert not {child for _, child in trees[0]} & {child for _, child in trees[1]}


def test_the_nearest_placed_person_is_the_one_with_the_goal_that_is_sent() -> None:
    goal = {
        "frame_id": "map",
        "x": 0.0,
        "y": 0.0,
        "yaw": 0.0,
        "quaternion": {"x": 0, "y": 0, "z": 0, "w": 1},
        "score": 1,
        "observed_class": 0,
        "ring_m": 1.5,
    }
    near, far = person(1, at=(2.0, 0.0)), person(2, at=(5.0, 0.0))
    near_goal, far_goal = (p.model_copy(update={"goal": scene.PoseOut.model_validate(goal)}) for p in (near, far))
    assert scene.nearest_placed([far_goal, near_goal]) is near_goal
    assert scene.nearest_placed([near, far]) is None


def test_the_image_format_is_told_by_its_magic_bytes() -> None:
    assert scene.image_format(b"\xff\xd8\xff\xe0rest") == "jpeg"
    assert scene.image_format(b"\x89PNG\r\n\x1a\nrest") == "png"
    assert scene.image_format(b"RIFF....WEBP") is None


boxes = st.lists(
    st.tuples(st.floats(0, 600), st.floats(0, 400), st.floats(10, 80), st.floats(20, 300)),
    min_size=1,
    max_size=8,
)


@settings(max_examples=1000, deadline=None)
@given(boxes)
def test_labels_never_overlap_where_the_image_has_room_for_them(people: list[tuple[float, float, float, float]]) -> None:
    texts = [f"#{i} 123° c4" for i in range(len(people))]
    placed = scene.place_labels(people, texts, 480)
    for i, a in enumerate(placed):
        for b in placed[i + 1 :]:
            assert not a.overlaps(b), (a, b)
    tallest = max(range(len(people)), key=lambda i: people[i][3])
    assert placed[tallest].y == max(scene.LABEL_FONT_PX + 3, people[tallest][1] - 4)  # the nearest keeps the place above its box


def test_two_neighbours_labels_are_put_on_two_rows() -> None:
    placed = scene.place_labels([(100, 100, 40, 120), (110, 102, 40, 118)], ["#1 10° c0", "#2 20° c0"], 480)
    assert placed[0].y != placed[1].y and not placed[0].overlaps(placed[1])
