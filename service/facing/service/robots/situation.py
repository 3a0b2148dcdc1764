"""Where the camera sits on the robot and where the robot is, at each frame's own stamp: from the
robot's tf (``/tf_static`` for the camera's mount, ``/tf`` for the robot in the map) where it has
them, else from what the command line gives (``--camera-height-m``, ``--camera-pitch-rad``,
``--robot``). The bag command and the live node ask the same questions here, so a bag and a live
robot place people the same way.

What cannot be found is said once, loudly (a missing ``CameraInfo``, a camera frame tf does not
know): a robot's operator sees why positions or goals are missing instead of guessing.
"""

from __future__ import annotations

import argparse
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from facing.core.geometry import CameraModel, camera_model_from_pose
from facing.service.planning.planner import Pose2D
from facing.service.robots.answers import FrameNames
from facing.service.robots.bag_frames import PINHOLE_DISTORTIONS, Intrinsics
from facing.service.robots.interfaces import Stamp
from facing.service.robots.transforms import Transform, TransformBuffer, TransformError

log = logging.getLogger("facing")


@dataclass(frozen=True)
class Fallbacks:
    """What the command line says where the robot's tf says nothing."""

    camera_height_m: float | None = None
    camera_pitch_rad: float = 0.0
    robot: Pose2D | None = None


def robot_pose(text: str) -> Pose2D:
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--robot takes x,y,yaw in the map frame (metres, radians), not {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise argparse.ArgumentTypeError(f"--robot takes finite numbers, not {text!r}")
    return Pose2D(x, y, yaw)


def add_situation_flags(parser: argparse.ArgumentParser) -> None:
    """The flags the bag command and the node share: where the camera's intrinsics, mount and the
    robot's pose come from, and the frames' names."""
    parser.add_argument("--camera-info-topic", help="the CameraInfo topic (default: image_transport's, beside the base image topic)")
    parser.add_argument("--camera-height-m", type=float, help="the camera's height above the floor, where tf has no mount for it")
    parser.add_argument(
        "--camera-pitch-rad", type=float, default=0.0, help="the camera's downward tilt (positive looks down), where tf has no mount"
    )
    parser.add_argument("--robot", type=robot_pose, help="the robot's pose in the map frame, x,y,yaw, where tf has none")
    parser.add_argument("--odom-topic", default="/odom", help="nav_msgs/Odometry that places the robot where /tf does not")
    parser.add_argument("--base-frame", default=FrameNames.base, help="the robot's base frame: people's positions (REP-120)")
    parser.add_argument("--map-frame", default=FrameNames.map, help="the frame goals are in (REP-105: map, or odom)")


def fallbacks_of(args: argparse.Namespace) -> Fallbacks:
    return Fallbacks(args.camera_height_m, args.camera_pitch_rad, args.robot)


def names_of(args: argparse.Namespace) -> FrameNames:
    return FrameNames(base=args.base_frame, map=args.map_frame)


def add_transforms(buffer: TransformBuffer, message: Any, static: bool) -> None:
    """A ``tf2_msgs/msg/TFMessage`` (any object with its fields) into the buffer. tf2 names frames
    without a leading slash; a slash some old drivers write is dropped."""
    for t in message.transforms:
        translation = t.transform.translation
        rotation = t.transform.rotation
        buffer.add(
            str(t.header.frame_id).lstrip("/"),
            str(t.child_frame_id).lstrip("/"),
            Stamp.of(t.header.stamp).ns,
            (float(translation.x), float(translation.y), float(translation.z)),
            (float(rotation.x), float(rotation.y), float(rotation.z), float(rotation.w)),
            static,
        )


class Odometry:
    """``nav_msgs/msg/Odometry`` into the buffer as the transform header frame ← child frame (odom ←
    base), where tf does not carry that transform already: a robot whose odometry is not broadcast
    on tf still moves its goals. Where tf has it, tf wins and the odometry is not read."""

    def __init__(self, buffer: TransformBuffer) -> None:
        self.buffer = buffer
        self.children: set[str] = set()  # the frames this odometry places

    def add(self, message: Any) -> bool:
        """Whether the message went into the buffer."""
        parent, child = str(message.header.frame_id).lstrip("/"), str(message.child_frame_id).lstrip("/")
        if not parent or not child or (child not in self.children and self.buffer.parent_of(child) is not None):
            return False
        self.children.add(child)
        at, turn = message.pose.pose.position, message.pose.pose.orientation
        self.buffer.add(
            parent, child, Stamp.of(message.header.stamp).ns, (float(at.x), float(at.y), float(at.z)),
            (float(turn.x), float(turn.y), float(turn.z), float(turn.w)),
        )  # fmt: skip
        return True


class Situation:
    """The camera model and the robot's pose for a frame, and what was said about them."""

    def __init__(
        self, names: FrameNames, fallbacks: Fallbacks, transforms: TransformBuffer, say: Callable[[str], None] | None = None
    ) -> None:
        self.names = names
        self.fallbacks = fallbacks
        self.transforms = transforms
        self.say = say or log.warning
        self.said: set[str] = set()
        self.camera_from_tf = False  # the last frame's camera came from tf
        self.robot_from_tf = False

    def once(self, key: str, text: str) -> None:
        if key not in self.said:
            self.said.add(key)
            self.say(text)

    def camera(self, intrinsics: Intrinsics | None, optical_frame: str, stamp: Stamp) -> CameraModel | None:
        """The camera's model at ``stamp``: its mount from tf (base frame ← the image's frame),
        else at ``--camera-height-m`` and ``--camera-pitch-rad`` over the base frame's origin;
        None without intrinsics or either."""
        self.camera_from_tf = False
        if intrinsics is None:
            return None
        if intrinsics.distortion_model not in PINHOLE_DISTORTIONS and intrinsics.distortion_model:
            self.once(
                "distortion",
                f"CameraInfo's distortion model {intrinsics.distortion_model!r} is not one of {PINHOLE_DISTORTIONS}: it is ignored",
            )
        mount = self.lookup(self.names.base, optical_frame.lstrip("/"), stamp) if optical_frame else None
        if mount is not None:
            try:
                model = camera_model_from_pose(
                    intrinsics.fx,
                    intrinsics.fy,
                    intrinsics.cx,
                    intrinsics.cy,
                    mount.rotation.as_matrix(),
                    mount.translation,
                    intrinsics.distortion,
                )
            except ValueError as exc:
                self.once("mount", f"tf puts the camera {optical_frame} where no floor point can be seen ({exc}): no floor positions")
                return None
            self.camera_from_tf = True
            return model
        if self.fallbacks.camera_height_m is None:
            self.once(
                "no-mount",
                f"no transform {self.names.base} ← {optical_frame or '(the image has no frame_id)'} on /tf_static or /tf and no "
                "--camera-height-m: no floor positions, no goals",
            )
            return None
        self.once("mount-fallback", f"no transform {self.names.base} ← {optical_frame}: the camera is taken at --camera-height-m")
        return CameraModel(
            fx=intrinsics.fx,
            fy=intrinsics.fy,
            cx=intrinsics.cx,
            cy=intrinsics.cy,
            height_m=self.fallbacks.camera_height_m,
            pitch_rad=self.fallbacks.camera_pitch_rad,
            distortion=list(intrinsics.distortion),
        )

    def robot(self, stamp: Stamp) -> Pose2D | None:
        """The robot's pose in the map frame at ``stamp``: tf's map ← base, else ``--robot``."""
        self.robot_from_tf = False
        pose = self.lookup(self.names.map, self.names.base, stamp)
        if pose is not None:
            self.robot_from_tf = True
            return Pose2D(float(pose.translation[0]), float(pose.translation[1]), pose.yaw)
        if self.fallbacks.robot is None:
            self.once("no-robot", f"no transform {self.names.map} ← {self.names.base} and no --robot: no goals")
        return self.fallbacks.robot

    def lookup(self, target: str, source: str, stamp: Stamp) -> Transform | None:
        if source not in self.transforms.frames():
            return None
        try:
            return self.transforms.lookup(target, source, stamp.ns)
        except TransformError as exc:
            self.once(f"{target}<-{source}", f"tf: {exc}")
            return None
