"""Where a camera's pixel lands on the floor and where the robot's pose puts a point in the map,
worked out from the pinhole model by the tests themselves, for checking the service's answers
against values it did not compute (core.geometry and planning compute them their own way)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence


def floor_point(camera: Mapping[str, float], u: float, v: float) -> tuple[float, float] | None:
    """The floor point (x forward, y left, metres; REP-103) seen at pixel (u, v), or None above the horizon.

    The camera looks forward, tilted down by ``pitch_rad`` = p: its forward axis is (cos p, 0, −sin p),
    the image's down is (−sin p, 0, −cos p) and the image's right is −y."""
    p = camera["pitch_rad"]
    forward = (math.cos(p), 0.0, -math.sin(p))
    down = (-math.sin(p), 0.0, -math.cos(p))
    right = (0.0, -1.0, 0.0)
    a, b = (u - camera["cx"]) / camera["fx"], (v - camera["cy"]) / camera["fy"]
    ray = [f + a * r + b * d for f, r, d in zip(forward, right, down)]
    if ray[2] >= 0:
        return None
    t = camera["height_m"] / -ray[2]
    return t * ray[0], t * ray[1]


def foot_on_floor(camera: Mapping[str, float], box: Sequence[float]) -> tuple[float, float] | None:
    """Where a person stands: the floor point of their box's foot point, the middle of its bottom edge."""
    x, y, w, h = box
    return floor_point(camera, x + w / 2, y + h)


def in_map(robot: Mapping[str, float], x: float, y: float) -> tuple[float, float]:
    """A base-frame point in the map frame, the robot at (x, y) facing ``yaw`` there."""
    c, s = math.cos(robot["yaw"]), math.sin(robot["yaw"])
    return robot["x"] + c * x - s * y, robot["y"] + s * x + c * y


def angle_between(a: float, b: float) -> float:
    """The smaller angle between two directions, radians in [0, π]."""
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))
