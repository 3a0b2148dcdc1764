"""Camera geometry: where on the floor a person stands, from their box and the camera model.

Frames follow ROS REP-103: the robot's base frame has x forward, y left, z up, metres and
radians. The camera sits ``height_m`` above a flat floor at the base frame's origin, looking
forward and pitched down by ``pitch_rad``; a box's bottom centre is the person's foot point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from facing.core.orientation import wrap_deg


class CameraModel(BaseModel):
    """Pinhole intrinsics in pixels, and the camera's mount on the robot."""

    fx: float = Field(gt=0, description="focal length along x, pixels")
    fy: float = Field(gt=0, description="focal length along y, pixels")
    cx: float = Field(description="principal point x, pixels")
    cy: float = Field(description="principal point y, pixels")
    height_m: float = Field(gt=0, le=50, description="camera centre above the floor, metres")
    pitch_rad: float = Field(0.0, ge=-math.pi / 2, le=math.pi / 2, description="downward tilt, radians (positive looks down)")


def pixel_ray(camera: CameraModel, u: float, v: float) -> NDArray[np.float64]:
    """The ray through pixel (u, v) in the base frame (x forward, y left, z up)."""
    optical = np.array([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0])
    level = np.array([optical[2], -optical[0], -optical[1]])  # optical (x right, y down, z forward) → z up
    c, s = math.cos(camera.pitch_rad), math.sin(camera.pitch_rad)
    pitch = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about +y: positive tips forward down
    return np.asarray(pitch @ level, dtype=np.float64)


def ground_point(camera: CameraModel, u: float, v: float) -> tuple[float, float] | None:
    """Where the ray through (u, v) meets the floor, or None at or above the horizon."""
    ray = pixel_ray(camera, u, v)
    if ray[2] >= -1e-9:
        return None
    t = camera.height_m / -ray[2]
    return float(t * ray[0]), float(t * ray[1])


def project_ground(camera: CameraModel, x: float, y: float) -> tuple[float, float]:
    """The pixel of floor point (x, y): the inverse of ``ground_point``."""
    c, s = math.cos(camera.pitch_rad), math.sin(camera.pitch_rad)
    base = np.array([x, y, -camera.height_m])
    level = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]]) @ base  # undo the pitch
    optical = np.array([-level[1], -level[2], level[0]])
    return float(camera.fx * optical[0] / optical[2] + camera.cx), float(camera.fy * optical[1] / optical[2] + camera.cy)


@dataclass(frozen=True)
class FloorPosition:
    """A person on the floor in the robot's base frame (REP-103: x forward, y left)."""

    x: float
    y: float
    range_m: float
    facing_yaw: float  # where the person faces, radians counter-clockwise from +x, in (−π, π]


def person_position(camera: CameraModel, box: tuple[float, float, float, float], theta_deg: float) -> FloorPosition | None:
    """A person's floor position, range and facing yaw in the base frame, from their box's foot
    point and their θ (orientation.md: the facing yaw is the bearing from person to camera plus θ)."""
    x, y, w, h = box
    point = ground_point(camera, x + w / 2, y + h)
    if point is None:
        return None
    px, py = point
    bearing_to_camera = math.atan2(-py, -px)
    facing = math.radians(float(wrap_deg(math.degrees(bearing_to_camera) + theta_deg)))
    if facing > math.pi:
        facing -= 2 * math.pi
    return FloorPosition(round(px, 3), round(py, 3), round(math.hypot(px, py), 3), round(facing, 4))
