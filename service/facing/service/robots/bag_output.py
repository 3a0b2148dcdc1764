"""What Facing writes into a ROS 2 bag, per processed frame (REP-103 axes, θ of docs/orientation.md):

- ``/facing/persons``, ``facing_msgs/msg/PersonArray``: each person's box, class, θ, its
  confidence and sources, track id, and floor position. ``vision_msgs`` is not in rosbags' type
  store, so the bag carries these definitions itself (``PERSON_MSG``, ``PERSON_ARRAY_MSG``) and any
  reader of the bag can decode them.
- ``/facing/positions``, ``geometry_msgs/msg/PoseArray`` in ``base_link``: the people found on the
  floor, yaw where they face.
- ``/facing/goal`` and ``/facing/second_look``, ``geometry_msgs/msg/PoseStamped`` in the map's frame:
  the nearest person's, where a robot pose is known.
- ``/facing/markers``, ``visualization_msgs/msg/MarkerArray``: an arrow on the floor and a label for
  each person, so RViz and Foxglove show them as they are.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from facing.service.frames.stream import StreamPerson

PERSON_MSG = """\
# One person Facing sees in a camera frame (facing.service.robots.bag_output).
int32 track_id
float64[4] box                   # x, y, w, h in pixels of the frame
int32 orientation_class          # k: theta in [45k - 22.5, 45k + 22.5) degrees
float64 theta_deg                # where the body faces, docs/orientation.md: 0 facing the camera, counter-clockwise
float64 confidence               # the largest class probability
string[] sources                 # what the answer weighs: net, keypoints, landmarks
bool has_position                # whether pose holds a floor position
geometry_msgs/Pose pose          # on the floor in base_link (REP-103), yaw where the person faces
"""
PERSON_ARRAY_MSG = """\
# Every person Facing sees in one camera frame.
std_msgs/Header header
facing_msgs/Person[] persons
"""
PERSON, PERSON_ARRAY = "facing_msgs/msg/Person", "facing_msgs/msg/PersonArray"
POSE_ARRAY, POSE_STAMPED, MARKER_ARRAY = (
    "geometry_msgs/msg/PoseArray",
    "geometry_msgs/msg/PoseStamped",
    "visualization_msgs/msg/MarkerArray",
)
TOPICS = {
    "/facing/persons": PERSON_ARRAY,
    "/facing/positions": POSE_ARRAY,
    "/facing/goal": POSE_STAMPED,
    "/facing/second_look": POSE_STAMPED,
    "/facing/markers": MARKER_ARRAY,
}
BASE_FRAME = "base_link"


def typestore() -> Any:
    """ROS 2 Humble's standard types and Facing's two."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register({**get_types_from_msg(PERSON_MSG, PERSON), **get_types_from_msg(PERSON_ARRAY_MSG, PERSON_ARRAY)})
    return store


class Messages:
    """Facing's answers for one frame as ROS messages."""

    def __init__(self, store: Any) -> None:
        self.store = store
        self.types = store.types

    def time(self, seconds: float) -> Any:
        whole = int(seconds)
        return self.types["builtin_interfaces/msg/Time"](sec=whole, nanosec=int(round((seconds - whole) * 1e9)))

    def header(self, seconds: float, frame_id: str) -> Any:
        return self.types["std_msgs/msg/Header"](stamp=self.time(seconds), frame_id=frame_id)

    def pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        t = self.types
        q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        return t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z), orientation=q)

    def person(self, p: StreamPerson) -> Any:
        position, orientation = p.seen.position, p.seen.person.orientation
        pose = self.pose(position.x, position.y, position.facing_yaw) if position else self.pose(0.0, 0.0, 0.0)
        return self.types[PERSON](
            track_id=p.track.track_id,
            box=np.asarray(p.seen.person.box, dtype=np.float64),
            orientation_class=orientation.class_,
            theta_deg=orientation.continuous_deg,
            confidence=float(max(orientation.probabilities)),
            sources=list(orientation.sources),
            has_position=position is not None,
            pose=pose,
        )

    def persons(self, seconds: float, frame_id: str, persons: list[StreamPerson]) -> Any:
        return self.types[PERSON_ARRAY](header=self.header(seconds, frame_id), persons=[self.person(p) for p in persons])

    def positions(self, seconds: float, persons: list[StreamPerson]) -> Any:
        placed = [p.seen.position for p in persons if p.seen.position is not None]
        return self.types[POSE_ARRAY](
            header=self.header(seconds, BASE_FRAME), poses=[self.pose(at.x, at.y, at.facing_yaw) for at in placed]
        )

    def pose_stamped(self, seconds: float, frame_id: str, x: float, y: float, yaw: float) -> Any:
        return self.types[POSE_STAMPED](header=self.header(seconds, frame_id), pose=self.pose(x, y, yaw))

    def markers(self, seconds: float, persons: list[StreamPerson]) -> Any:
        t = self.types
        marker = t["visualization_msgs/msg/Marker"]
        vector = t["geometry_msgs/msg/Vector3"]
        # DELETEALL first: the people of the frame before are gone unless they are drawn again.
        made = [marker(**self._marker_fields(seconds, 0, 0, 3, self.pose(0.0, 0.0, 0.0), vector(x=1.0, y=1.0, z=1.0), ""))]
        for p in persons:
            if p.seen.position is None:
                continue
            at, track_id = p.seen.position, p.track.track_id
            made.append(
                marker(
                    **self._marker_fields(
                        seconds, 2 * track_id + 1, 0, 0, self.pose(at.x, at.y, at.facing_yaw), vector(x=0.6, y=0.08, z=0.08), ""
                    )
                )
            )
            text = f"{track_id}: {p.seen.person.orientation.continuous_deg:.0f}°"
            made.append(
                marker(
                    **self._marker_fields(
                        seconds, 2 * track_id + 2, 9, 0, self.pose(at.x, at.y, 0.0, 1.9), vector(x=0.0, y=0.0, z=0.25), text
                    )
                )
            )
        return t[MARKER_ARRAY](markers=made)

    def _marker_fields(self, seconds: float, marker_id: int, kind: int, action: int, pose: Any, scale: Any, text: str) -> dict[str, Any]:
        """A marker's every field (kind 0 an arrow, 9 text; action 0 add, 3 delete all)."""
        t = self.types
        return {
            "header": self.header(seconds, BASE_FRAME),
            "ns": "facing",
            "id": marker_id,
            "type": kind,
            "action": action,
            "pose": pose,
            "scale": scale,
            "color": t["std_msgs/msg/ColorRGBA"](r=1.0, g=0.55, b=0.0, a=1.0),
            "lifetime": t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            "frame_locked": False,
            "points": [],
            "colors": [],
            "texture_resource": "",
            "texture": t["sensor_msgs/msg/CompressedImage"](header=self.header(0.0, ""), format="", data=np.zeros(0, np.uint8)),
            "uv_coordinates": [],
            "text": text,
            "mesh_resource": "",
            "mesh_file": t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
            "mesh_use_embedded_materials": False,
        }
