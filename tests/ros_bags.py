"""Bags laid out as a ROS 2 robot records them, written here with ``rosbags`` and ROS 2 Humble's
standard types alone (not with Facing's ``camera_bag``): image_transport's camera topics
(``/front_cam/image_raw`` or ``…/compressed``, ``/front_cam/camera_info`` beside the base topic),
``/tf_static`` with the camera's mount, ``/tf`` with a robot that drives, stamps with every digit
of their nanoseconds, and record times a little after the stamps, as a real recorder's are."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
FIRST_STAMP_NS = 1_700_000_000_142_857_142
PERIOD_NS = 142_857_143  # 7 frames a second, so stamps end in every digit
RECORD_LAG_NS = 31_415_926  # the recorder logs each message this long after its stamp
OPTICAL_FRAME = "front_cam_optical_frame"
# REP-103's optical frame in a z-up frame: x right, y down, z forward.
OPTICAL_IN_LEVEL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class Mount:
    """The camera on the robot: base_footprint ← camera (metres, radians)."""

    x: float = 0.2
    y: float = -0.1
    z: float = 1.4
    yaw: float = 0.15
    pitch: float = 0.3
    roll: float = 0.0

    def rotation(self) -> NDArray[np.float64]:
        """base ← optical."""
        level = Rotation.from_euler("ZYX", [self.yaw, self.pitch, self.roll]).as_matrix()
        return np.asarray(level @ OPTICAL_IN_LEVEL)


def time(nanoseconds: int) -> Any:
    return T["builtin_interfaces/msg/Time"](sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def header(nanoseconds: int, frame_id: str) -> Any:
    return T["std_msgs/msg/Header"](stamp=time(nanoseconds), frame_id=frame_id)


def transform(nanoseconds: int, parent: str, child: str, xyz: Sequence[float], rotation: NDArray[np.float64]) -> Any:
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(nanoseconds, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])),
            rotation=T["geometry_msgs/msg/Quaternion"](x=float(x), y=float(y), z=float(z), w=float(w)),
        ),
    )


def camera_info(nanoseconds: int, width: int, height: int, k: Sequence[float], d: Sequence[float]) -> Any:
    fx, fy, cx, cy = k
    return T["sensor_msgs/msg/CameraInfo"](
        header=header(nanoseconds, OPTICAL_FRAME),
        height=height,
        width=width,
        distortion_model="plumb_bob",
        d=np.array(d, dtype=np.float64),
        k=np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], dtype=np.float64),
        r=np.eye(3).reshape(-1),
        p=np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], dtype=np.float64),
        binning_x=0,
        binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def robot_at(index: int) -> tuple[float, float, float]:
    """The robot's pose in the map at frame ``index``: it drives forward and turns left."""
    return 1.0 + 0.25 * index, -0.5 + 0.05 * index, 0.1 + 0.04 * index


def write_robot_bag(
    path: Path,
    frames: Sequence[NDArray[np.uint8]],
    compressed: bool = True,
    k: Sequence[float] = (700.0, 700.0, 384.0, 288.0),
    d: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0),
    mount: Mount | None = Mount(),
    drive: bool = True,
    corrupt_at: int | None = None,
    odometry: bool = False,
    odom_topic: str = "/odom",
) -> list[int]:
    """A robot's bag of RGB ``frames``; the stamps (ns) of the frames written. ``drive``: the robot
    drives, on ``/tf`` (map ← base_footprint), or with ``odometry`` on ``odom_topic`` (odom ← base_footprint)
    alone, as a robot that does not broadcast its odometry on tf."""
    image_topic = "/front_cam/image_raw/compressed" if compressed else "/front_cam/image_raw"
    image_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    stamps = []
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        images = writer.add_connection(image_topic, image_type, typestore=STORE)
        infos = writer.add_connection("/front_cam/camera_info", "sensor_msgs/msg/CameraInfo", typestore=STORE)
        tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=STORE)
        odom = writer.add_connection(odom_topic, "nav_msgs/msg/Odometry", typestore=STORE) if odometry else None
        if mount is not None:
            static = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=STORE)
            mounted = transform(FIRST_STAMP_NS, "base_footprint", OPTICAL_FRAME, (mount.x, mount.y, mount.z), mount.rotation())
            message = T["tf2_msgs/msg/TFMessage"](transforms=[mounted])
            writer.write(static, FIRST_STAMP_NS, STORE.serialize_cdr(message, "tf2_msgs/msg/TFMessage"))
        for index, rgb in enumerate(frames):
            stamp = FIRST_STAMP_NS + index * PERIOD_NS
            logged = stamp + RECORD_LAG_NS
            if drive:
                # /tf at the frame's stamp and half a period after: the frame's pose is a sample, the next one's is interpolated
                for at, step in ((stamp, index), (stamp + PERIOD_NS // 2, index + 0.5)):
                    x, y, yaw = robot_at(step)  # type: ignore[arg-type]
                    moved = transform(at, "map", "base_footprint", (x, y, 0.0), Rotation.from_euler("z", yaw).as_matrix())
                    if odom is not None:
                        writer.write(odom, at, STORE.serialize_cdr(odometry_message(moved), "nav_msgs/msg/Odometry"))
                        continue
                    writer.write(tf, at, STORE.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=[moved]), "tf2_msgs/msg/TFMessage"))
            height, width = rgb.shape[:2]
            writer.write(infos, logged, STORE.serialize_cdr(camera_info(stamp, width, height, k, d), "sensor_msgs/msg/CameraInfo"))
            if index == corrupt_at:
                writer.write(images, logged, b"\x00\x01\x00\x00\xff\xff\xff\x7f")  # a CDR header, then a length past the end
            elif compressed:
                jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92])[1].reshape(-1)
                message = T[image_type](header=header(stamp, OPTICAL_FRAME), format="rgb8; jpeg compressed bgr8", data=jpeg)
                writer.write(images, logged, STORE.serialize_cdr(message, image_type))
            else:
                message = T[image_type](
                    header=header(stamp, OPTICAL_FRAME),
                    height=height,
                    width=width,
                    encoding="rgb8",
                    is_bigendian=0,
                    step=width * 3,
                    data=rgb.reshape(-1),
                )
                writer.write(images, logged, STORE.serialize_cdr(message, image_type))
            stamps.append(stamp)
    return stamps


def odometry_message(moved: Any) -> Any:
    """``nav_msgs/msg/Odometry`` of a transform's pose, in ``odom``."""
    shift, turn = moved.transform.translation, moved.transform.rotation
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=shift.x, y=shift.y, z=shift.z), orientation=turn)
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0), angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    )
    return T["nav_msgs/msg/Odometry"](
        header=header(moved.header.stamp.sec * 1_000_000_000 + moved.header.stamp.nanosec, "odom"),
        child_frame_id="base_footprint",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def yaw_of(q: Any) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
