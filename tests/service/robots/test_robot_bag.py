"""The bag command on bags laid out as a ROS 2 robot records them (``tests/ros_bags.py``, written
with rosbags' standard types alone): image_transport's camera topics, the camera's mount on
``/tf_static``, a robot driving on ``/tf``, stamps with all their nanoseconds. What comes out is read
back with a plain type store and with the mcap reader, and checked against values worked out
here: the mount's rays to the floor, the robot's pose at each stamp."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from facing.service.config.settings import load_settings
from facing.service.frames.networks import Networks
from facing.service.robots.bag import PartialBag, main, run_bag
from facing.service.robots.bag_frames import BagError
from facing.service.robots.camera_bag import video_frames
from tests.ros_bags import FIRST_STAMP_NS, OPTICAL_FRAME, PERIOD_NS, RECORD_LAG_NS, Mount, robot_at, write_robot_bag, yaw_of

K = (700.0, 700.0, 384.0, 288.0)


@pytest.fixture(scope="module")
def networks() -> Networks:
    return Networks.load(load_settings([]))


@pytest.fixture(scope="module")
def frames(video_path: Path) -> list[np.ndarray]:
    return [rgb for _, rgb in video_frames(video_path, 6)]


def read_bag(bag: Path) -> tuple[dict[str, list[tuple[int, Any, bytes]]], dict[str, Any]]:
    """Every message by topic as (log time, message, raw CDR), and each topic's connection."""
    found: dict[str, list[tuple[int, Any, bytes]]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        connections = {c.topic: c for c in reader.connections}
        for connection, logged, raw in reader.messages():
            found.setdefault(connection.topic, []).append((logged, reader.deserialize(raw, connection.msgtype), bytes(raw)))
    return found, connections


def floor_point(mount: Mount, u: float, v: float, k: tuple[float, ...] = K) -> tuple[float, float]:
    """Where pixel (u, v)'s ray from the mounted camera meets the floor, in base_footprint."""
    fx, fy, cx, cy = k
    ray = mount.rotation() @ np.array([(u - cx) / fx, (v - cy) / fy, 1.0])
    t = mount.z / -ray[2]
    return mount.x + t * ray[0], mount.y + t * ray[1]


def stamp_ns(message: Any) -> int:
    if hasattr(message, "markers"):
        message = message.markers[0]
    return int(message.header.stamp.sec) * 1_000_000_000 + int(message.header.stamp.nanosec)


def test_a_robots_bag_comes_out_with_positions_goals_transforms_and_its_exact_stamps(
    tmp_path: Path, frames: list[np.ndarray], networks: Networks
) -> None:
    stamps = write_robot_bag(tmp_path / "in", frames)  # /front_cam/image_raw/compressed, /front_cam/camera_info
    done = run_bag(tmp_path / "in", tmp_path / "out", progress=False, networks=networks, copy_images=True)
    assert done.frames == 6 and done.topic == "/front_cam/image_raw/compressed" and done.out == tmp_path / "out"
    out, connections = read_bag(tmp_path / "out")
    persons = out["/facing/persons"]
    # Every answer carries its image's stamp to the nanosecond, and is logged when the image was.
    for topic in ("/facing/persons", "/facing/positions", "/facing/markers", "/facing/goal"):
        assert [stamp_ns(m) for _, m, _ in out[topic]] == stamps, topic
        assert [logged for logged, _, _ in out[topic]] == [s + RECORD_LAG_NS for s in stamps], topic
    mount = Mount()
    for index, (_, message, _) in enumerate(persons):
        assert message.header.frame_id == OPTICAL_FRAME and message.pose_frame_id == "base_footprint"
        assert message.view_source == "given" and message.camera_height == pytest.approx(mount.z, abs=1e-6)
        assert len(message.persons) >= 3
        for person in message.persons:
            assert 0 <= person.theta < 2 * math.pi and person.orientation_class in range(8)
            assert sum(person.probabilities) == pytest.approx(1.0, abs=1e-4)  # rounded as the JSON answers are
            assert person.has_pose
            expected = floor_point(mount, person.box_x + person.box_width / 2, person.box_y + person.box_height)
            assert (person.pose.position.x, person.pose.position.y) == pytest.approx(expected, abs=2e-3)
        # The goal is planned around the nearest person where /tf puts the robot at this frame's stamp.
        nearest = min(message.persons, key=lambda p: math.hypot(p.pose.position.x, p.pose.position.y))
        rx, ry, ryaw = robot_at(index)
        px = rx + math.cos(ryaw) * nearest.pose.position.x - math.sin(ryaw) * nearest.pose.position.y
        py = ry + math.sin(ryaw) * nearest.pose.position.x + math.cos(ryaw) * nearest.pose.position.y
        goal = out["/facing/goal"][index][1]
        assert goal.header.frame_id == "map"
        assert 0.5 - 1e-6 <= math.hypot(goal.pose.position.x - px, goal.pose.position.y - py) <= 2.0 + 1e-6
        assert (
            abs(
                math.remainder(
                    yaw_of(goal.pose.orientation) - math.atan2(py - goal.pose.position.y, px - goal.pose.position.x), 2 * math.tau
                )
            )
            < 1e-3
        )
    # /tf holds the robot's own transforms, copied, and a frame for each person; /tf_static the mount.
    tf = [t for _, m, _ in out["/tf"] for t in m.transforms]
    assert {t.child_frame_id for t in tf if t.header.frame_id == "map"} == {"base_footprint"}
    people = [t for t in tf if t.child_frame_id.startswith("facing/person_")]
    assert {t.header.frame_id for t in people} == {"base_footprint"} and len(people) == sum(len(m.persons) for _, m, _ in persons)
    for t in people:
        q = t.transform.rotation
        assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, abs_tol=1e-9)
    (static,) = [t for _, m, _ in out["/tf_static"] for t in m.transforms]
    assert (static.header.frame_id, static.child_frame_id) == ("base_footprint", OPTICAL_FRAME)
    # The images come out as they went in: their topic, type and bytes.
    source, _ = read_bag(tmp_path / "in")
    assert [raw for _, _, raw in out["/front_cam/image_raw/compressed"]] == [raw for _, _, raw in source["/front_cam/image_raw/compressed"]]
    assert connections["/front_cam/image_raw/compressed"].msgtype == "sensor_msgs/msg/CompressedImage"
    # Every topic offers its QoS; /tf_static is latched, as tf2 publishes it.
    metadata = yaml.safe_load((tmp_path / "out" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"] for t in metadata["topics_with_message_count"]}
    assert all(offered.values()), offered
    assert "transient_local" in str(offered["/tf_static"]).lower() or "durability: 1" in str(offered["/tf_static"])


def test_the_mcap_reader_sees_the_inputs_record_times_and_facings_own_definitions(
    tmp_path: Path, frames: list[np.ndarray], networks: Networks
) -> None:
    from mcap.reader import make_reader

    stamps = write_robot_bag(tmp_path / "in", frames[:3])
    run_bag(tmp_path / "in", tmp_path / "out", progress=False, networks=networks)
    (file,) = (tmp_path / "out").glob("*.mcap")
    with file.open("rb") as stream:
        reader = make_reader(stream)
        logged = {}
        for schema, channel, message in reader.iter_messages():
            logged.setdefault(channel.topic, []).append(message.log_time)
            if channel.topic == "/facing/persons":
                assert schema is not None and schema.name == "facing_msgs/msg/PersonArray"
                assert b"float64 theta" in schema.data and b"pose_frame_id" in schema.data
    assert logged["/facing/persons"] == [s + RECORD_LAG_NS for s in stamps]


def test_a_moving_robot_moves_its_goals_and_a_mount_on_tf_static_places_people(
    tmp_path: Path, frames: list[np.ndarray], networks: Networks
) -> None:
    """The same frames, once on a robot standing still at the first pose, once driving: the
    positions are the same, the goals follow the robot."""
    still = [frames[0]] * 4
    write_robot_bag(tmp_path / "moving", still)
    write_robot_bag(tmp_path / "standing", still, drive=False)
    moving = read_bag(run_bag(tmp_path / "moving", tmp_path / "a", progress=False, networks=networks).out)[0]
    x, y, yaw = robot_at(0)
    from facing.service.planning.planner import Pose2D

    standing = read_bag(run_bag(tmp_path / "standing", tmp_path / "b", progress=False, networks=networks, robot=Pose2D(x, y, yaw)).out)[0]
    positions = [[(p.position.x, p.position.y) for p in m.poses] for _, m, _ in moving["/facing/positions"]]
    assert positions == [[(p.position.x, p.position.y) for p in m.poses] for _, m, _ in standing["/facing/positions"]]
    goals_moving = [(m.pose.position.x, m.pose.position.y) for _, m, _ in moving["/facing/goal"]]
    goals_standing = [(m.pose.position.x, m.pose.position.y) for _, m, _ in standing["/facing/goal"]]
    assert goals_moving[0] == pytest.approx(goals_standing[0], abs=1e-6)
    for index in range(1, 4):
        # The robot has driven (0.25, 0.05) per frame and turned: the same person's goal moves with it.
        assert math.dist(goals_moving[index], goals_standing[index]) > 0.2
    # With --robot and no /tf, the bag carries that pose on /tf for every frame, so RViz shows it.
    tf = [t for _, m, _ in standing["/tf"] for t in m.transforms if t.header.frame_id == "map"]
    assert len(tf) == 4 and all(t.transform.translation.x == pytest.approx(x) for t in tf)


def test_odometry_places_the_robot_where_tf_does_not(tmp_path: Path, frames: list[np.ndarray], networks: Networks) -> None:
    """A robot that publishes nav_msgs/Odometry and not its tf: goals in odom follow it as they follow /tf's map."""
    still = [frames[0]] * 3
    write_robot_bag(tmp_path / "tf", still)
    write_robot_bag(tmp_path / "odom", still, odometry=True)
    from facing.service.robots.answers import FrameNames

    by_tf = read_bag(run_bag(tmp_path / "tf", tmp_path / "a", progress=False, networks=networks).out)[0]
    by_odom = read_bag(run_bag(tmp_path / "odom", tmp_path / "b", progress=False, networks=networks, names=FrameNames(map="odom")).out)[0]
    assert [m.header.frame_id for _, m, _ in by_odom["/facing/goal"]] == ["odom"] * 3
    tf_goals = [(m.pose.position.x, m.pose.position.y) for _, m, _ in by_tf["/facing/goal"]]
    odom_goals = [(m.pose.position.x, m.pose.position.y) for _, m, _ in by_odom["/facing/goal"]]
    assert np.allclose(odom_goals, tf_goals, atol=1e-6) and math.dist(tf_goals[0], tf_goals[2]) > 0.2


def test_odometry_is_read_from_the_topic_named(tmp_path: Path, frames: list[np.ndarray], networks: Networks) -> None:
    """``--odom-topic``: a robot's odometry on a topic of its own places it; left at ``/odom`` it is not read."""
    write_robot_bag(tmp_path / "in", [frames[0]] * 2, odometry=True, odom_topic="/wheel/odometry")
    from facing.service.robots.answers import FrameNames

    names = FrameNames(map="odom")
    named = read_bag(
        run_bag(tmp_path / "in", tmp_path / "a", progress=False, networks=networks, names=names, odom_topic="/wheel/odometry").out
    )[0]
    assert [m.header.frame_id for _, m, _ in named["/facing/goal"]] == ["odom"] * 2
    unnamed = read_bag(run_bag(tmp_path / "in", tmp_path / "b", progress=False, networks=networks, names=names).out)[0]
    assert not unnamed.get("/facing/goal")  # no robot pose at all: no goals


def test_the_bag_detecting_the_next_frame_while_finishing_one_writes_what_one_at_a_time_does(
    tmp_path: Path, frames: list[np.ndarray], networks: Networks
) -> None:
    """stream.pipeline (the default) against --stream.pipeline false on a driving robot's frames:
    the same bytes on every topic, in the same order (the frames' own cameras and poses follow them)."""
    write_robot_bag(tmp_path / "in", frames)
    pipelined = read_bag(run_bag(tmp_path / "in", tmp_path / "a", progress=False, networks=networks).out)[0]
    one_at_a_time = run_bag(tmp_path / "in", tmp_path / "b", progress=False, networks=networks, service_args=["--stream.pipeline", "false"])
    expected = read_bag(one_at_a_time.out)[0]
    assert len(pipelined["/facing/persons"]) == len(frames) and any(m.persons for _, m, _ in pipelined["/facing/persons"])
    assert {topic: [(t, raw) for t, _, raw in got] for topic, got in pipelined.items()} == {
        topic: [(t, raw) for t, _, raw in got] for topic, got in expected.items()
    }


def test_the_lens_distortion_moves_the_foot_points_as_opencv_undistorts_them(
    tmp_path: Path, frames: list[np.ndarray], networks: Networks
) -> None:
    d = (-0.28, 0.09, 0.001, -0.0005, 0.0)
    write_robot_bag(tmp_path / "in", frames[:1], d=d)
    out = read_bag(run_bag(tmp_path / "in", tmp_path / "out", progress=False, networks=networks).out)[0]
    fx, fy, cx, cy = K
    matrix = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    for person in out["/facing/persons"][0][1].persons:
        foot = np.array([[[person.box_x + person.box_width / 2, person.box_y + person.box_height]]])
        u, v = cv2.undistortPoints(foot, matrix, np.array(d), P=matrix)[0, 0]
        assert (person.pose.position.x, person.pose.position.y) == pytest.approx(floor_point(Mount(), u, v), abs=5e-3)


def test_positions_asked_for_without_a_camera_info_are_refused_by_name(tmp_path: Path, frames: list[np.ndarray]) -> None:
    write_robot_bag(tmp_path / "in", frames[:1])
    with pytest.raises(BagError, match="no calibrated sensor_msgs/msg/CameraInfo on /elsewhere/camera_info"):
        run_bag(tmp_path / "in", tmp_path / "out", camera_info_topic="/elsewhere/camera_info", progress=False)
    assert main([str(tmp_path / "in"), str(tmp_path / "out"), "--camera-info-topic", "/elsewhere/camera_info"]) == 2
    assert not (tmp_path / "out").exists()


def test_a_frame_that_breaks_leaves_a_partial_bag_named_so_never_one_that_looks_complete(
    tmp_path: Path, frames: list[np.ndarray], networks: Networks, capsys: pytest.CaptureFixture[str]
) -> None:
    write_robot_bag(tmp_path / "in", frames[:5], corrupt_at=3)
    with pytest.raises(PartialBag, match=r"message 3: does not deserialize .*the 3 frames before it are in .*out\.partial"):
        run_bag(tmp_path / "in", tmp_path / "out", progress=False, networks=networks)
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name != "in"] == ["out.partial"]
    kept = read_bag(tmp_path / "out.partial")[0]
    assert len(kept["/facing/persons"]) == 3
    # A second run refuses to write beside the partial one, until it is moved away.
    with pytest.raises(BagError, match=r"out\.partial exists"):
        run_bag(tmp_path / "in", tmp_path / "out", progress=False, networks=networks)


def test_a_first_frame_that_cannot_be_read_leaves_no_bag(tmp_path: Path, frames: list[np.ndarray], networks: Networks) -> None:
    write_robot_bag(tmp_path / "in", frames[:3], corrupt_at=0)
    with pytest.raises(PartialBag, match="no frame was written, so no bag was left"):
        run_bag(tmp_path / "in", tmp_path / "out", progress=False, networks=networks)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]


@pytest.mark.slow
@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_keeps_the_frames_so_far_as_a_partial_bag_without_a_traceback(
    tmp_path: Path, video_path: Path, stop: signal.Signals
) -> None:
    write_robot_bag(tmp_path / "in", [rgb for _, rgb in video_frames(video_path, 60)])
    command = [sys.executable, "-m", "facing.service.robots.bag", str(tmp_path / "in"), str(tmp_path / "out")]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "TQDM_MININTERVAL": "0"}
    )
    deadline = time.monotonic() + 120
    scratch = tmp_path / f".out.writing-{process.pid}"
    while not (scratch.exists() and any(scratch.rglob("*.mcap"))) and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(3)  # a few frames in
    process.send_signal(stop)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted: stopped after" in stderr and "out.partial (a partial bag)" in stderr
    assert not (tmp_path / "out").exists() and not scratch.exists()
    kept = read_bag(tmp_path / "out.partial")[0]
    assert 0 < len(kept["/facing/persons"]) < 60
    assert [stamp_ns(m) for _, m, _ in kept["/facing/persons"]] == [
        FIRST_STAMP_NS + i * PERIOD_NS for i in range(len(kept["/facing/persons"]))
    ]
