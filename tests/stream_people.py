"""A stream's people as the frame's path gives them, made by hand for tests of what shows them."""

from __future__ import annotations

import math

from facing.core.geometry import FloorPosition
from facing.core.orientation import class_to_angle
from facing.service.frames.perceiver import SeenPerson
from facing.service.frames.stream import StreamPerson
from facing.service.perception.pipeline import Orientation, Person
from facing.service.planning.planner import Candidate, Pose2D
from facing.service.tracking.tracking import TrackedPerson


def person(
    track_id: int = 3,
    theta: float = 0.0,
    box: tuple[float, float, float, float] = (100, 50, 40, 120),
    at: tuple[float, float] | None = (4.0, 1.0),
    goal: Pose2D | None = None,
) -> StreamPerson:
    """Someone facing ``theta`` (their track's fused θ too) in ``box``, standing ``at`` (x, y) in the
    robot's base frame or nowhere on the floor, with a goal where one is given."""
    k = round(theta / 45) % 8
    orientation = Orientation(k, float(class_to_angle(k)), theta, (0.125,) * 8)
    position = None if at is None else FloorPosition(at[0], at[1], math.hypot(*at), math.atan2(-at[1], -at[0]) + math.radians(theta))
    planned = None if goal is None else Candidate(goal.x, goal.y, goal.yaw, 1.5, 0, 1.0, 1.0, 1.0, 1.0, 1.0)
    seen = SeenPerson(Person(box, 0.9, orientation), position, None, planned, None)
    return StreamPerson(seen, TrackedPerson(track_id, theta, None, 0.0, "heights/s", theta, 0.0))
