"""The tests' robot on a DDS graph, as a camera driver and tf publish and a subscriber reads: a
participant with the hand-written ROS 2 types of ``tests/ros2_types.py``, publishing vtest.avi's
frames with their ``CameraInfo``, a driving robot on ``/tf`` and the camera's mount on
``/tf_static``, and reading Facing's answers."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from scipy.spatial.transform import Rotation

from tests import ros2_types as ros
from tests.ros_bags import FIRST_STAMP_NS, OPTICAL_FRAME, PERIOD_NS, Mount, robot_at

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


def publish_mount(robot: Robot, mount: Mount | None = None) -> None:
    """The camera's mount on /tf_static, latched: the node gets it whenever it joins."""
    mount = mount or Mount()
    placed = transform(FIRST_STAMP_NS, "base_footprint", OPTICAL_FRAME, (mount.x, mount.y, mount.z), mount.rotation())
    robot.tf_static.write(ros.TFMessage([placed]))
