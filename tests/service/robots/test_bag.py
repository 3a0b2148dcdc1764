"""The bag command on a real bag of vtest.avi frames: its output bag read back with rosbags (a
plain type store, so the bag carries Facing's message definitions) and the mcap reader, against
values worked out apart: PETS09-S2L1's ground-truth boxes and the pinhole model's floor points."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.planning.planner import Pose2D
from facing.service.robots.bag import main, run_bag
from facing.service.robots.bag_frames import BagError, Intrinsics, read_frames
from facing.service.robots.camera_bag import video_frames, write_camera_bag
from tests.foxglove_client import read_recording
from tests.frames import gt_boxes, iou
from tests.geometry import angle_between, foot_on_floor, in_map

# PETS's camera looks down from about 7 m; these put the walkers a few metres away, as a robot's would.
INTRINSICS = Intrinsics(fx=700.0, fy=700.0, cx=384.0, cy=288.0, width=768, height=576)


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory, video_path: Path) -> Path:
    bag = tmp_path_factory.mktemp("in") / "bag"
    write_camera_bag(bag, video_frames(video_path, 6), compressed=True, intrinsics=INTRINSICS)
    return bag


def box_of(person: Any) -> list[float]:
    return [person.box_x, person.box_y, person.box_width, person.box_height]


def messages_by_topic(bag: Path) -> dict[str, list[object]]:
    found: dict[str, list[object]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for connection, _, raw in reader.messages():
            found.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return found


def test_the_output_bag_holds_the_walkers_where_the_camera_puts_them_and_their_goals(
    tmp_path: Path, source: Path, video_path: Path
) -> None:
    done = run_bag(source, tmp_path / "out", camera_height_m=2.0, camera_pitch_rad=0.35, robot=Pose2D(1.0, 2.0, 0.3), progress=False)
    assert done.frames == 6 and done.topic == "/camera/image_raw/compressed"  # image_transport's name for it
    out = messages_by_topic(tmp_path / "out")
    assert {t: len(m) for t, m in out.items() if t != "/facing/second_look"} == {
        "/facing/persons": 6,
        "/facing/positions": 6,
        "/facing/markers": 6,
        "/facing/goal": 6,
        "/tf": 12,  # per frame, the robot's pose --robot gives and the people's frames
        "/tf_static": 1,  # the camera's mount --camera-height-m gives
    }
    camera = {"fx": INTRINSICS.fx, "fy": INTRINSICS.fy, "cx": INTRINSICS.cx, "cy": INTRINSICS.cy, "height_m": 2.0, "pitch_rad": 0.35}
    robot = {"x": 1.0, "y": 2.0, "yaw": 0.3}
    for index, (sent, goal) in enumerate(zip(out["/facing/persons"], out["/facing/goal"])):
        persons = sent.persons  # type: ignore[attr-defined]
        boxes = np.array([box_of(p) for p in persons])
        truth = gt_boxes(index + 1)  # the bag's frame k is PETS09-S2L1's frame k + 1
        assert len(boxes) == len(truth) and (iou(boxes, truth).max(axis=1) >= 0.5).all()  # the walkers, each found
        assert all(p.orientation_class in range(8) and p.sources for p in persons)
        for person in persons:
            x, y = foot_on_floor(camera, box_of(person))  # type: ignore[misc]
            assert person.has_pose and (person.pose.position.x, person.pose.position.y) == pytest.approx((x, y), abs=2e-3)
        # The goal is planned for the nearest person, in the map: a ring's radius from where the
        # robot's pose puts them, looking at them.
        nearest = min(persons, key=lambda p: math.hypot(p.pose.position.x, p.pose.position.y))
        px, py = in_map(robot, nearest.pose.position.x, nearest.pose.position.y)
        gx, gy = goal.pose.position.x, goal.pose.position.y  # type: ignore[attr-defined]
        assert 0.5 - 1e-6 <= math.hypot(gx - px, gy - py) <= 2.0 + 1e-6
        yaw = 2 * math.atan2(goal.pose.orientation.z, goal.pose.orientation.w)  # type: ignore[attr-defined]
        assert angle_between(yaw, math.atan2(py - gy, px - gx)) < 1e-3
    positions = out["/facing/positions"][0]
    assert positions.header.frame_id == "base_footprint" and len(positions.poses) == len(out["/facing/persons"][0].persons)  # type: ignore[attr-defined]
    markers = out["/facing/markers"][0].markers  # type: ignore[attr-defined]
    assert markers[0].action == 3 and {m.type for m in markers[1:]} == {0, 9}  # delete-all, then arrows and labels
    assert out["/facing/goal"][0].header.frame_id == "map"  # type: ignore[attr-defined]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in out["/facing/persons"]]  # type: ignore[attr-defined]
    assert stamps == [round(when * 1e9) for when, _ in video_frames(video_path, 6)]  # the bag's time, not the clock's


def test_the_command_says_a_missing_topic_and_leaves_no_output(tmp_path: Path, source: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(source), str(tmp_path / "out"), "--topic", "/front/image"]) == 2
    assert "no topic /front/image; its image topics are /camera/image_raw/compressed" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_output_bag_must_be_new(tmp_path: Path, source: Path) -> None:
    (tmp_path / "out").mkdir()
    with pytest.raises(BagError, match="must be a new folder"):
        run_bag(source, tmp_path / "out", progress=False)


def test_with_images_the_output_bag_plays_alone(tmp_path: Path, source: Path) -> None:
    run_bag(source, tmp_path / "out", copy_images=True, progress=False)
    frames = messages_by_topic(tmp_path / "out")["/camera/image_raw/compressed"]  # the input's own topic and type
    sent = messages_by_topic(source)["/camera/image_raw/compressed"]
    assert len(frames) == 6 and frames[0].format == "jpeg"  # type: ignore[attr-defined]
    assert all(np.array_equal(a.data, b.data) for a, b in zip(frames, sent))  # type: ignore[attr-defined]


def test_a_bad_frame_midway_stops_the_run_and_the_frames_before_stay_readable(tmp_path: Path, video_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    from facing.service.robots.camera_bag import TYPESTORE, image_message

    source = tmp_path / "in"
    with Writer(source, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/camera/image_raw", "sensor_msgs/msg/Image", typestore=TYPESTORE)
        for n, (when, rgb) in enumerate(video_frames(video_path, 3)):
            message = image_message(rgb, when, "camera")
            if n == 2:
                message = type(message)(**{**message.__dict__, "encoding": "bayer_rggb8"})
            writer.write(connection, int(when * 1e9) + 1, TYPESTORE.serialize_cdr(message, "sensor_msgs/msg/Image"))
    with pytest.raises(BagError, match="/camera/image_raw, message 2: encoding 'bayer_rggb8'.*the 2 frames before it are in"):
        run_bag(source, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()  # nothing that looks complete
    assert len(messages_by_topic(tmp_path / "out.partial")["/facing/persons"]) == 2


def test_the_bag_commands_foxglove_recording_shows_the_bags_answers(tmp_path: Path, source: Path) -> None:
    recording = tmp_path / "view.mcap"
    before_ns = time.time_ns()
    assert (
        main([str(source), str(tmp_path / "out"), "--camera-height-m", "2", "--robot", "1,2,0.3", "--foxglove-record", str(recording)]) == 0
    )
    after_ns = time.time_ns()
    persons = [len(m.persons) for m in messages_by_topic(tmp_path / "out")["/facing/persons"]]  # type: ignore[attr-defined]
    recorded = read_recording(recording)
    counts: dict[str, int] = {}
    for r in recorded:
        counts[r.topic] = counts.get(r.topic, 0) + 1
    assert {t: n for t, n in counts.items() if t != "/facing/bag/second_look"} == {
        f"/facing/bag/{name}": 6 for name in ("image", "annotations", "scene", "goal", "calibration", "tf")
    }
    assert [len(r.message.texts) for r in recorded if r.topic == "/facing/bag/annotations"] == persons
    assert all(r.message.format == "jpeg" for r in recorded if r.topic == "/facing/bag/image")
    # The messages carry the bag's stamps (0 s, 0.1 s, … after 1970); they are logged on the wall
    # clock as the command published them, one log time per frame, in the bag's order.
    stamps = [round(frame.stamp_s * 1e9) for frame in read_frames(source)]
    assert stamps[0] == 0 and len(stamps) == 6
    assert all(before_ns <= r.log_time_ns <= after_ns for r in recorded)
    logged: dict[int, set[int]] = {}
    for r in recorded:
        (stamp,) = r.stamps_ns()
        logged.setdefault(stamp, set()).add(r.log_time_ns)
    assert sorted(logged) == stamps and all(len(times) == 1 for times in logged.values())
    assert [min(logged[s]) for s in stamps] == sorted(min(logged[s]) for s in stamps)


def test_a_recording_that_exists_is_refused_before_the_bag_is_read(
    tmp_path: Path, source: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "view.mcap").write_bytes(b"mine")
    assert main([str(source), str(tmp_path / "out"), "--foxglove-record", str(tmp_path / "view.mcap")]) == 2
    assert "exists: a recording is never written over" in capsys.readouterr().err
    assert (tmp_path / "view.mcap").read_bytes() == b"mine" and not (tmp_path / "out").exists()


def test_bags_read_through_given_networks_answer_as_bags_read_alone(tmp_path: Path, source: Path) -> None:
    """A caller's loaded networks (the bag benchmark's) serve bag after bag and stay the caller's."""
    alone = run_bag(source, tmp_path / "alone", progress=False)
    networks = Networks.load(load_settings([]))
    first = run_bag(source, tmp_path / "first", progress=False, networks=networks)
    second = run_bag(source, tmp_path / "second", progress=False, networks=networks)
    assert (first.frames, first.persons) == (second.frames, second.persons) == (alone.frames, alone.persons)
    expected = [[box_of(p) for p in m.persons] for m in messages_by_topic(tmp_path / "alone")["/facing/persons"]]  # type: ignore[attr-defined]
    for out in ("first", "second"):
        got = [[box_of(p) for p in m.persons] for m in messages_by_topic(tmp_path / out)["/facing/persons"]]  # type: ignore[attr-defined]
        assert got == expected
    assert networks.perceiver.perceive(np.zeros((64, 64, 3), dtype=np.uint8)).persons == []  # still open
