"""The live ROS 2 node, ``python -m facing.service.robots.ros2``, as a robot meets it: a second,
independent DDS participant (its types written by hand from the ROS 2 ``.msg`` files,
``tests/ros2_types.py``) publishes vtest.avi's frames as a camera driver would, with its
``CameraInfo``, the camera's mount on ``/tf_static`` and a driving robot on ``/tf``, and reads what
comes back on the standard topics. Loopback only (``CYCLONEDDS_URI``), so CI runs it."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from scipy.spatial.transform import Rotation

from facing.service.robots.camera_bag import video_frames
from tests import ros2_types as ros
from tests.ros_bags import FIRST_STAMP_NS, OPTICAL_FRAME, PERIOD_NS, Mount, robot_at, write_robot_bag

pytestmark = pytest.mark.slow
K = (700.0, 700.0, 384.0, 288.0)
RELIABLE = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(50))
LATCHED = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.TransientLocal, Policy.History.KeepLast(1))


def stamp(nanoseconds: int) -> ros.Time:
    return ros.Time(nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)


def stamp_ns(header: ros.Header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def transform(nanoseconds: int, parent: str, child: str, xyz: tuple[float, float, float], rotation: np.ndarray) -> ros.TransformStamped:
    x, y, z, w = (float(v) for v in Rotation.from_matrix(rotation).as_quat())
    return ros.TransformStamped(ros.Header(stamp(nanoseconds), parent), child, ros.Transform(ros.Vector3(*xyz), ros.Quaternion(x, y, z, w)))


def camera_info(nanoseconds: int) -> ros.CameraInfo:
    fx, fy, cx, cy = K
    return ros.CameraInfo(
        ros.Header(stamp(nanoseconds), OPTICAL_FRAME), 576, 768, "plumb_bob", [0.0] * 5,
        [fx, 0, cx, 0, fy, cy, 0, 0, 1], [1.0, 0, 0, 0, 1, 0, 0, 0, 1], [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], 0, 0,
        ros.RegionOfInterest(0, 0, 0, 0, False),
    )  # fmt: skip


@dataclass
class Robot:
    """The test's side of the DDS graph: a camera driver, tf, and a subscriber to Facing's answers."""

    participant: DomainParticipant
    compressed: bool

    def __post_init__(self) -> None:
        p = self.participant
        image_type = ros.CompressedImage if self.compressed else ros.Image
        topic = "rt/front_cam/image_raw/compressed" if self.compressed else "rt/front_cam/image_raw"
        self.images = DataWriter(p, Topic(p, topic, image_type), qos=RELIABLE)  # a reliable driver: the node reads best effort
        self.info = DataWriter(p, Topic(p, "rt/front_cam/camera_info", ros.CameraInfo), qos=RELIABLE)
        self.tf = DataWriter(p, Topic(p, "rt/tf", ros.TFMessage), qos=RELIABLE)
        self.tf_static = DataWriter(p, Topic(p, "rt/tf_static", ros.TFMessage), qos=LATCHED)
        self.persons = DataReader(p, Topic(p, "rt/facing/persons", ros.PersonArray), qos=RELIABLE)
        self.positions = DataReader(p, Topic(p, "rt/facing/positions", ros.PoseArray), qos=RELIABLE)
        self.goals = DataReader(p, Topic(p, "rt/facing/goal", ros.PoseStamped), qos=RELIABLE)
        self.frames_tf = DataReader(p, Topic(p, "rt/tf", ros.TFMessage), qos=RELIABLE)
        self.received: dict[str, list[Any]] = {"persons": [], "positions": [], "goals": [], "tf": []}

    def wait_for_the_node(self, timeout_s: float = 30.0) -> None:
        """Until discovery has matched the camera to the node's reader and the node's answers to ours:
        a best-effort reader gets nothing written before it matched."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if (
                self.images.get_matched_subscriptions()
                and self.persons.get_matched_publications()
                and self.goals.get_matched_publications()
            ):
                return
            time.sleep(0.05)
        raise AssertionError("the node's readers and writers were not discovered")

    def publish(self, index: int, rgb: np.ndarray, with_info: bool = True) -> int:
        at = FIRST_STAMP_NS + index * PERIOD_NS
        x, y, yaw = robot_at(index)
        self.tf.write(ros.TFMessage([transform(at, "map", "base_footprint", (x, y, 0.0), Rotation.from_euler("z", yaw).as_matrix())]))
        if with_info:
            self.info.write(camera_info(at))
        header = ros.Header(stamp(at), OPTICAL_FRAME)
        if self.compressed:
            jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92])[1]
            self.images.write(ros.CompressedImage(header, "rgb8; jpeg compressed bgr8", list(jpeg.tobytes())))
        else:
            height, width = rgb.shape[:2]
            self.images.write(ros.Image(header, height, width, "rgb8", 0, width * 3, list(rgb.tobytes())))
        return at

    def take(self) -> None:
        for name, reader in (("persons", self.persons), ("positions", self.positions), ("goals", self.goals), ("tf", self.frames_tf)):
            self.received[name].extend(reader.take(N=100))

    def wait_for_answer(self, at: int, timeout_s: float = 60.0) -> ros.PersonArray:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.take()
            for message in self.received["persons"]:
                if stamp_ns(message.header) == at:
                    time.sleep(0.1)  # the frame's other answers are written just after its persons
                    self.take()
                    return message
            time.sleep(0.02)
        raise AssertionError(f"no /facing/persons for the frame stamped {at} within {timeout_s} s")


@pytest.fixture
def dds_env(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """The node's environment and the test's own: Cyclone DDS reads its configuration when a
    process's first participant joins the domain."""
    monkeypatch.setenv("CYCLONEDDS_URI", ros.loopback_config())
    monkeypatch.setenv("ROS_DOMAIN_ID", str(20 + os.getpid() % 200))
    return dict(os.environ)


@pytest.fixture
def node(dds_env: dict[str, str], request: pytest.FixtureRequest) -> Iterator[subprocess.Popen[str]]:
    topic = "/front_cam/image_raw/compressed" if getattr(request, "param", True) else "/front_cam/image_raw"
    # A budget no frame reaches: every frame detected whole and everyone read, as the bag command does.
    env = {**dds_env, "FACING_STREAM__BUDGET_MS": "1000000"}
    command = [sys.executable, "-m", "facing.service.robots.ros2", "--image-topic", topic]
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    lines = []
    while True:
        line = process.stderr.readline()
        assert line, f"the node ended before it was ready: {''.join(lines)}"
        lines.append(line)
        if line.strip().endswith("ready"):
            break
    process.lines = lines  # type: ignore[attr-defined]
    yield process
    if process.poll() is None:
        process.kill()
        process.communicate()


def stop(process: subprocess.Popen[str]) -> str:
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 0, stderr
    return "".join(process.lines) + stderr  # type: ignore[attr-defined]


@pytest.mark.parametrize("node", [True, False], ids=["compressed", "raw"], indirect=True)
def test_a_second_participant_gets_every_answer_on_the_standard_topics_with_its_images_stamps(
    node: subprocess.Popen[str], dds_env: dict[str, str], video_path: Path, tmp_path: Path
) -> None:
    compressed = "compressed" in " ".join(node.args)  # type: ignore[arg-type]
    frames = [rgb for _, rgb in video_frames(video_path, 5)]
    participant = DomainParticipant(int(dds_env["ROS_DOMAIN_ID"]))
    robot = Robot(participant, compressed)
    robot.wait_for_the_node()
    mount = Mount()
    robot.tf_static.write(
        ros.TFMessage([transform(FIRST_STAMP_NS, "base_footprint", OPTICAL_FRAME, (mount.x, mount.y, mount.z), mount.rotation())])
    )
    # The first frame comes before any CameraInfo: answered, without positions, and said once.
    first = robot.wait_for_answer(robot.publish(0, frames[0], with_info=False))
    assert first.persons and not any(p.has_pose for p in first.persons)
    answers = [robot.wait_for_answer(robot.publish(index, rgb)) for index, rgb in enumerate(frames) if index > 0]
    log = stop(node)
    assert log.count("no CameraInfo on /front_cam/camera_info yet") == 1
    assert "stopped: 5 frames received, 5 answered, 0 replaced by a newer one, 0 failed" in log
    stamps = [FIRST_STAMP_NS + i * PERIOD_NS for i in range(1, 5)]
    assert [stamp_ns(a.header) for a in answers] == stamps
    assert sorted(stamp_ns(m.header) for m in robot.received["positions"]) == [FIRST_STAMP_NS, *stamps]
    assert sorted(stamp_ns(m.header) for m in robot.received["goals"]) == stamps
    for message in robot.received["tf"]:
        for t in message.transforms:
            q = t.transform.rotation
            assert all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)) and math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1, abs_tol=1e-9)
    # Positions where the bag command puts them for the same frames, mount and robot; goals that
    # follow the robot /tf moves.
    from facing.service.robots.bag import run_bag
    from tests.service.robots.test_robot_bag import read_bag

    write_robot_bag(tmp_path / "in", frames, compressed=compressed)
    bagged = read_bag(run_bag(tmp_path / "in", tmp_path / "out", progress=False).out)[0]
    for live, (_, offline, _) in zip(answers, bagged["/facing/persons"][1:]):
        live_points = sorted((round(p.pose.position.x, 3), round(p.pose.position.y, 3)) for p in live.persons)
        offline_points = sorted((round(p.pose.position.x, 3), round(p.pose.position.y, 3)) for p in offline.persons)
        assert len(live_points) == len(offline_points)
        assert np.allclose(live_points, offline_points, atol=2e-3)
    live_goals = {stamp_ns(m.header): (m.pose.position.x, m.pose.position.y) for m in robot.received["goals"]}
    offline_goals = {stamp_ns(m.header): (m.pose.position.x, m.pose.position.y) for _, m, _ in bagged["/facing/goal"]}
    for at in stamps:
        assert live_goals[at] == pytest.approx(offline_goals[at], abs=2e-3)
