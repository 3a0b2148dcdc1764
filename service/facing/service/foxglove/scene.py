"""One frame's answer as Foxglove messages, with no server: pure functions from the stream's plain
answer (``frames.stream``) to ``foxglove.messages`` (``view.py`` publishes them).

Frames (REP-103, as the answers): ``map`` → ``base_link`` is the robot's pose, where one is known;
``base_link`` is the robot's base frame on the floor (x forward, y left, z up), where people's
positions are; ``camera`` is the camera centre at (``x_m``, ``y_m``, ``height_m``) in it, turned by
``yaw_rad``, ``pitch_rad`` and ``roll_rad`` (``core.geometry``: Rz · Ry · Rx);
``camera_optical`` is the same point with the image's axes (x right, y down, z forward), the frame
of the image and its calibration. A stream's own frames carry its name (``stream-1/base_link``,
as a ROS tf prefix would): the map is every stream's, and two streams' robots and cameras each
keep their own branch of the one tree that Foxglove's 3D panel draws. ``at_s`` is always the frame's
capture time (seconds), what the messages' ``timestamp`` fields carry; the log time they are sent
and recorded at is the server's receive time, which ``view.py`` gives. θ follows docs/orientation.md: on the image an arrow points down
for a person facing the camera and right for one facing image-right, as the live page draws it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from foxglove.messages import (
    ArrowPrimitive,
    CameraCalibration,
    Color,
    CompressedImage,
    FrameTransform,
    FrameTransforms,
    ImageAnnotations,
    LinePrimitive,
    LinePrimitiveLineType,
    Point2,
    Point3,
    PointsAnnotation,
    PointsAnnotationType,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    TextAnnotation,
    TextPrimitive,
    Timestamp,
    Vector3,
)
from scipy.spatial.transform import Rotation

from facing.client.labels import place_labels
from facing.core.geometry import CameraModel, camera_rotation
from facing.service.frames.stream import StreamPerson
from facing.service.planning.planner import Pose2D

MAP, BASE, CAMERA, OPTICAL = "map", "base_link", "camera", "camera_optical"


@dataclass(frozen=True)
class Frames:
    """A stream's frame names: the shared map, and its own robot base, camera and optical frame."""

    map: str = MAP
    base: str = BASE
    camera: str = CAMERA
    optical: str = OPTICAL

    @classmethod
    def of_stream(cls, name: str) -> Frames:
        return cls(base=f"{name}/{BASE}", camera=f"{name}/{CAMERA}", optical=f"{name}/{OPTICAL}")


# The live page's colours, by track id, so that a person has one colour in both views.
COLOURS = ["#4287f5", "#f58230", "#3cb44b", "#e6194b", "#911eb4", "#46f0f0", "#f032e6", "#d2f53c"]
LABEL_FONT_PX = 13.0
LABEL_CHAR_PX = 7.5  # a label's width per character at LABEL_FONT_PX, near enough to keep labels apart
# camera → camera_optical: the image's axes (x right, y down, z forward) in REP-103's (x forward, y left, z up).
OPTICAL_ROTATION = Quaternion(x=-0.5, y=0.5, z=-0.5, w=0.5)


def timestamp(seconds: float) -> Timestamp:
    whole = math.floor(seconds)
    return Timestamp(whole, min(int(round((seconds - whole) * 1e9)), 999_999_999))


def colour(track_id: int, alpha: float = 1.0) -> Color:
    hex_colour = COLOURS[track_id % len(COLOURS)]
    r, g, b = (int(hex_colour[i : i + 2], 16) / 255 for i in (1, 3, 5))
    return Color(r=r, g=g, b=b, a=alpha)


def yaw_rotation(yaw: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def floor_pose(x: float, y: float, yaw: float, z: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=yaw_rotation(yaw))


def transforms(at_s: float, robot: Pose2D | None, camera: CameraModel | None, frames: Frames = Frames()) -> FrameTransforms:
    """map → base_link where the robot's pose is known; base_link → camera → camera_optical where the camera is."""
    stamp = timestamp(at_s)
    made: list[FrameTransform] = []
    if robot is not None:
        made.append(
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=frames.map,
                child_frame_id=frames.base,
                translation=Vector3(x=robot.x, y=robot.y, z=0.0),
                rotation=yaw_rotation(robot.yaw),
            )
        )
    if camera is not None:
        # A positive pitch about y turns +x (forward) down: the camera looks down (CameraModel).
        rotation = Quaternion(x=0.0, y=math.sin(camera.pitch_rad / 2), z=0.0, w=math.cos(camera.pitch_rad / 2))
        if camera.roll_rad != 0.0 or camera.yaw_rad != 0.0:  # Rz(yaw) · Ry(pitch) · Rx(roll); else the pitch alone, as it always was
            x, y, z, w = (float(c) for c in Rotation.from_matrix(camera_rotation(camera)).as_quat())
            rotation = Quaternion(x=x, y=y, z=z, w=w)
        made.append(
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=frames.base,
                child_frame_id=frames.camera,
                translation=Vector3(x=camera.x_m, y=camera.y_m, z=camera.height_m),
                rotation=rotation,
            )
        )
        made.append(
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=frames.camera,
                child_frame_id=frames.optical,
                translation=Vector3(x=0.0, y=0.0, z=0.0),
                rotation=OPTICAL_ROTATION,
            )
        )
    return FrameTransforms(transforms=made)


def calibration(at_s: float, camera: CameraModel, width: int, height: int, frames: Frames = Frames()) -> CameraCalibration:
    """The pinhole model of ``camera`` and its lens's distortion, so that Foxglove's 3D panel can show
    the image in the scene: ROS's plumb_bob takes 5 coefficients (4 are k3 = 0 short), its
    rational_polynomial 8."""
    fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    distortion = [*camera.distortion, 0.0] if len(camera.distortion) == 4 else list(camera.distortion) or [0.0] * 5
    return CameraCalibration(
        timestamp=timestamp(at_s),
        frame_id=frames.optical,
        width=width,
        height=height,
        distortion_model="rational_polynomial" if len(distortion) == 8 else "plumb_bob",
        D=distortion,
        K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    )


def image_format(data: bytes) -> str | None:
    """``jpeg`` or ``png`` for bytes Foxglove can show as they are, else None."""
    if data.startswith(b"\xff\xd8\xff"):
        return "jpeg"
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "png"
    return None


def compressed_image(at_s: float, data: bytes, format_name: str, frames: Frames = Frames()) -> CompressedImage:
    return CompressedImage(timestamp=timestamp(at_s), frame_id=frames.optical, data=data, format=format_name)


def shown_theta(person: StreamPerson) -> float:
    """The θ the views show: the track's fused one, as the live page does."""
    return person.track.fused_deg


def label(person: StreamPerson) -> str:
    return f"#{person.track.track_id} {round(shown_theta(person))}° c{person.seen.person.orientation.class_}"


def image_annotations(at_s: float, persons: Sequence[StreamPerson], image_height: int) -> ImageAnnotations:
    """Each person's box, an arrow where they face and a label (track id, θ, class) on the image."""
    stamp = timestamp(at_s)
    texts = [label(p) for p in persons]
    widths = [LABEL_CHAR_PX * len(text) for text in texts]
    labels = place_labels([p.seen.person.box for p in persons], widths, image_height, LABEL_FONT_PX + 3)
    points: list[PointsAnnotation] = []
    texts_out: list[TextAnnotation] = []
    for person, text, where in zip(persons, texts, labels):
        x, y, w, h = person.seen.person.box
        tint = colour(person.track.track_id)
        corners = [Point2(x=x, y=y), Point2(x=x + w, y=y), Point2(x=x + w, y=y + h), Point2(x=x, y=y + h)]
        points.append(
            PointsAnnotation(timestamp=stamp, type=PointsAnnotationType.LineLoop, points=corners, outline_color=tint, thickness=2.0)
        )
        theta = math.radians(shown_theta(person))
        length = max(14.0, 0.6 * w + 8)
        sx, sy = x + w / 2, y + h / 3
        shaft = [Point2(x=sx, y=sy), Point2(x=sx + length * math.sin(theta), y=sy + length * math.cos(theta))]
        points.append(
            PointsAnnotation(timestamp=stamp, type=PointsAnnotationType.LineList, points=shaft, outline_color=tint, thickness=3.0)
        )
        texts_out.append(
            TextAnnotation(
                timestamp=stamp,
                position=Point2(x=where.x, y=where.y),
                text=text,
                font_size=LABEL_FONT_PX,
                text_color=tint,
                background_color=Color(r=0.0, g=0.0, b=0.0, a=0.6),
            )
        )
    return ImageAnnotations(points=points, texts=texts_out)


def in_map(robot: Pose2D | None, x: float, y: float) -> tuple[float, float]:
    """A base_link point in the scene's frame: the map's where the robot's pose is known."""
    if robot is None:
        return x, y
    c, s = math.cos(robot.yaw), math.sin(robot.yaw)
    return robot.x + c * x - s * y, robot.y + s * x + c * y


def scene_frame(robot: Pose2D | None, frames: Frames = Frames()) -> str:
    return frames.base if robot is None else frames.map


def pose_arrow(pose: Pose2D, tint: Color) -> ArrowPrimitive:
    return ArrowPrimitive(
        pose=floor_pose(pose.x, pose.y, pose.yaw, 0.02),
        shaft_length=0.35,
        shaft_diameter=0.05,
        head_length=0.15,
        head_diameter=0.12,
        color=tint,
    )


def person_entity(
    at_s: float, person: StreamPerson, robot: Pose2D | None, trail: Iterable[tuple[float, float]], frames: Frames = Frames()
) -> SceneEntity | None:
    """A person on the floor: an arrow where they face, their label, their trail, and their goal
    (a bright arrow) and second look (a faint one) where the planner gave them; None off the floor."""
    seen, track_id = person.seen, person.track.track_id
    if seen.position is None:
        return None
    at = seen.position
    x, y = in_map(robot, at.x, at.y)
    yaw = at.facing_yaw + (robot.yaw if robot is not None else 0.0)
    tint = colour(track_id)
    arrows = [
        ArrowPrimitive(
            pose=floor_pose(x, y, yaw, 0.05), shaft_length=0.45, shaft_diameter=0.08, head_length=0.2, head_diameter=0.18, color=tint
        )
    ]
    if seen.goal is not None:
        arrows.append(pose_arrow(seen.goal.pose, tint))
    if seen.second_look is not None:
        arrows.append(pose_arrow(seen.second_look, colour(track_id, 0.4)))
    points = [Point3(x=px, y=py, z=0.01) for px, py in trail]
    lines = [LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=0.04, points=points, color=tint)] if len(points) > 1 else []
    text = TextPrimitive(
        pose=floor_pose(x, y, 0.0, 1.9), billboard=True, font_size=14.0, scale_invariant=True, color=tint, text=label(person)
    )
    return SceneEntity(
        timestamp=timestamp(at_s),
        frame_id=scene_frame(robot, frames),
        id=f"person-{track_id}",
        arrows=arrows,
        lines=lines,
        texts=[text],
    )


def scene_update(
    at_s: float,
    persons: Sequence[StreamPerson],
    robot: Pose2D | None,
    trails: dict[int, list[tuple[float, float]]],
    frames: Frames = Frames(),
) -> SceneUpdate:
    """Every person on the floor this frame; the people of the frame before are deleted first."""
    entities = [e for p in persons if (e := person_entity(at_s, p, robot, trails.get(p.track.track_id, []), frames)) is not None]
    return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=timestamp(at_s), type=SceneEntityDeletionType.All)], entities=entities)


def pose_in_frame(at_s: float, pose: Pose2D, frames: Frames = Frames()) -> PoseInFrame:
    """A pose in the map (goals and second looks are planned there)."""
    return PoseInFrame(timestamp=timestamp(at_s), frame_id=frames.map, pose=floor_pose(pose.x, pose.y, pose.yaw))
