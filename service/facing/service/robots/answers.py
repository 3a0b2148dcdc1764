"""One frame's answers as ROS 2 messages, the same for the bag command and the live node (REP-103
axes and radians; θ of docs/orientation.md), every one stamped with the image's own stamp:

- ``/facing/persons``, ``facing_msgs/msg/PersonArray`` (the interface package, ``ros/facing_msgs``):
  the image's header, how the frame's view was taken (given, estimated or assumed, and the camera's
  height), then each person's box, class, θ, probabilities, confidence, sources, track
  id and floor pose in the base frame;
- ``/facing/positions``, ``geometry_msgs/msg/PoseArray`` in the base frame: the people on the floor,
  yaw where they face;
- ``/facing/goal`` and ``/facing/second_look``, ``geometry_msgs/msg/PoseStamped`` in the map frame:
  the nearest person's, where the robot's pose is known;
- ``/facing/markers``, ``visualization_msgs/msg/MarkerArray``: an arrow on the floor and a label for
  each person, so RViz and Foxglove show them as they are;
- ``/tf``: each placed person as a frame ``<person prefix><track id>`` under the base frame, x where
  they face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from facing.service.frames.stream import FrameAnswer, StreamPerson
from facing.service.planning.planner import Pose2D
from facing.service.robots.interfaces import (
    MARKER_ARRAY,
    PERSON,
    PERSON_ARRAY,
    POSE_ARRAY,
    POSE_STAMPED,
    TF_MESSAGE,
    Stamp,
    typestore,
)

TOPICS = {
    "/facing/persons": PERSON_ARRAY,
    "/facing/positions": POSE_ARRAY,
    "/facing/goal": POSE_STAMPED,
    "/facing/second_look": POSE_STAMPED,
    "/facing/markers": MARKER_ARRAY,
    "/tf": TF_MESSAGE,
}


@dataclass(frozen=True)
class FrameNames:
    """The tf frames Facing's answers are in (REP-105 and REP-120 names by default)."""

    base: str = "base_footprint"  # the floor under the robot: people's positions
    map: str = "map"  # goals and second looks
    person_prefix: str = "facing/person_"  # each person's frame on /tf is this and the track id


@dataclass(frozen=True)
class Message:
    topic: str
    msgtype: str
    message: Any


def time(stamp: Stamp) -> Any:
    return typestore().types["builtin_interfaces/msg/Time"](sec=stamp.sec, nanosec=stamp.nanosec)


def header(stamp: Stamp, frame_id: str) -> Any:
    return typestore().types["std_msgs/msg/Header"](stamp=time(stamp), frame_id=frame_id)


def quaternion(yaw: float) -> Any:
    return typestore().types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def pose(x: float, y: float, yaw: float, z: float = 0.0) -> Any:
    t = typestore().types
    return t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z), orientation=quaternion(yaw))


def pose_stamped(stamp: Stamp, frame_id: str, at: Pose2D) -> Any:
    return typestore().types[POSE_STAMPED](header=header(stamp, frame_id), pose=pose(at.x, at.y, at.yaw))


def transform(stamp: Stamp, parent: str, child: str, translation: tuple[float, float, float], rotation_xyzw: tuple[float, ...]) -> Any:
    """A ``geometry_msgs/msg/TransformStamped``: ``child``'s pose in ``parent``."""
    t = typestore().types
    x, y, z, w = (float(v) for v in rotation_xyzw)
    return t["geometry_msgs/msg/TransformStamped"](
        header=header(stamp, parent),
        child_frame_id=child,
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=float(translation[0]), y=float(translation[1]), z=float(translation[2])),
            rotation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        ),
    )


def tf_message(transforms: list[Any]) -> Any:
    return typestore().types[TF_MESSAGE](transforms=transforms)


def person_message(p: StreamPerson) -> Any:
    position, orientation = p.seen.position, p.seen.person.orientation
    x, y, w, h = (float(v) for v in p.seen.person.box)
    return typestore().types[PERSON](
        track_id=p.track.track_id,
        box_x=x,
        box_y=y,
        box_width=w,
        box_height=h,
        orientation_class=orientation.class_,
        theta=math.radians(orientation.continuous_deg),
        probabilities=np.asarray(orientation.probabilities, dtype=np.float64),
        confidence=orientation.confidence,
        sources=list(orientation.sources),
        has_pose=position is not None,
        pose=pose(position.x, position.y, position.facing_yaw) if position else pose(0.0, 0.0, 0.0),
    )


def frame_messages(stamp: Stamp, camera_frame: str, answer: FrameAnswer, names: FrameNames) -> list[Message]:
    """Every message of one frame's answers, in the order above (goal and second look only where
    the nearest person has them, ``/tf`` only where someone is placed)."""
    t = typestore().types
    placed = [p for p in answer.persons if p.seen.position is not None]
    made = [
        Message(
            "/facing/persons",
            PERSON_ARRAY,
            t[PERSON_ARRAY](
                header=header(stamp, camera_frame),
                pose_frame_id=names.base,
                view_source=answer.view.source,
                view_elevated=answer.view.elevated,
                camera_height=math.nan if answer.view.camera_height_m is None else answer.view.camera_height_m,
                persons=[person_message(p) for p in answer.persons],
            ),
        ),
        Message(
            "/facing/positions",
            POSE_ARRAY,
            t[POSE_ARRAY](header=header(stamp, names.base), poses=[pose(*floor_pose(p)) for p in placed]),
        ),
        Message("/facing/markers", MARKER_ARRAY, markers(stamp, names.base, placed)),
    ]
    nearest = answer.nearest_with_goal()
    if nearest is not None and nearest.seen.goal is not None:
        made.append(Message("/facing/goal", POSE_STAMPED, pose_stamped(stamp, names.map, nearest.seen.goal.pose)))
        if nearest.seen.second_look is not None:
            made.append(Message("/facing/second_look", POSE_STAMPED, pose_stamped(stamp, names.map, nearest.seen.second_look)))
    if placed:
        frames = [
            transform(
                stamp, names.base, f"{names.person_prefix}{p.track.track_id}", (x, y, 0.0), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
            )
            for p in placed
            for x, y, yaw in [floor_pose(p)]
        ]
        made.append(Message("/tf", TF_MESSAGE, tf_message(frames)))
    return made


def floor_pose(p: StreamPerson) -> tuple[float, float, float]:
    at = p.seen.position
    assert at is not None
    return at.x, at.y, at.facing_yaw


def markers(stamp: Stamp, frame_id: str, placed: list[StreamPerson]) -> Any:
    t = typestore().types
    vector = t["geometry_msgs/msg/Vector3"]
    # DELETEALL first: the people of the frame before are gone unless they are drawn again.
    made = [marker(stamp, frame_id, 0, 0, 3, pose(0.0, 0.0, 0.0), vector(x=1.0, y=1.0, z=1.0), "")]
    for p in placed:
        x, y, yaw = floor_pose(p)
        track_id = p.track.track_id
        made.append(marker(stamp, frame_id, 2 * track_id + 1, 0, 0, pose(x, y, yaw), vector(x=0.6, y=0.08, z=0.08), ""))
        text = f"{track_id}: {p.seen.person.orientation.continuous_deg:.0f}°"
        made.append(marker(stamp, frame_id, 2 * track_id + 2, 9, 0, pose(x, y, 0.0, 1.9), vector(x=0.0, y=0.0, z=0.25), text))
    return t[MARKER_ARRAY](markers=made)


def marker(stamp: Stamp, frame_id: str, marker_id: int, kind: int, action: int, at: Any, scale: Any, text: str) -> Any:
    """A marker with its every field (kind 0 an arrow, 9 text; action 0 add, 3 delete all)."""
    t = typestore().types
    return t["visualization_msgs/msg/Marker"](
        header=header(stamp, frame_id),
        ns="facing",
        id=marker_id,
        type=kind,
        action=action,
        pose=at,
        scale=scale,
        color=t["std_msgs/msg/ColorRGBA"](r=1.0, g=0.55, b=0.0, a=1.0),
        lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=t["sensor_msgs/msg/CompressedImage"](header=header(Stamp(0, 0), ""), format="", data=np.zeros(0, np.uint8)),
        uv_coordinates=[],
        text=text,
        mesh_resource="",
        mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )
