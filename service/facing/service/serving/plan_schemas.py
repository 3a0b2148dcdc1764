"""The JSON shapes of planning: what ``/v1/plan`` and ``/v1/maps`` take and return.

Map frame, ROS REP-103: metres, radians, x forward, y left, yaw counter-clockwise from +x.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from facing.core.orientation import NUM_CLASSES, class_to_angle
from facing.service.planning.planner import Candidate, Plan, Pose2D, quaternion_from_yaw


class PersonPoseIn(BaseModel):
    x: float = Field(description="metres, map frame", allow_inf_nan=False)
    y: float = Field(description="metres, map frame", allow_inf_nan=False)
    facing_yaw: float | None = Field(None, description="where the person faces, radians in the map frame", allow_inf_nan=False)
    class_: int | None = Field(None, alias="class", ge=0, le=NUM_CLASSES - 1, description="or: the class the robot observed from its pose")
    continuous_deg: float | None = Field(None, description="or: the θ (degrees) the robot observed from its pose", allow_inf_nan=False)

    model_config = ConfigDict(populate_by_name=True)

    @model_validator(mode="after")
    def _one_facing(self) -> PersonPoseIn:
        given = [v is not None for v in (self.facing_yaw, self.class_, self.continuous_deg)]
        if sum(given) != 1:
            raise ValueError("give exactly one of facing_yaw, class or continuous_deg")
        return self

    @property
    def observed_deg(self) -> float | None:
        """θ as the robot observed it: the continuous one, or the class's centre."""
        if self.class_ is not None:
            return float(class_to_angle(self.class_))
        return self.continuous_deg


class RobotPoseIn(BaseModel):
    x: float = Field(description="metres, map frame", allow_inf_nan=False)
    y: float = Field(description="metres, map frame", allow_inf_nan=False)
    yaw: float = Field(0.0, description="radians, map frame", allow_inf_nan=False)

    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw)

    @classmethod
    def of(cls, pose: Pose2D | None) -> RobotPoseIn | None:
        return None if pose is None else cls(x=pose.x, y=pose.y, yaw=pose.yaw)


class SightingIn(BaseModel):
    """One look at the person: the robot's pose then, where it put the person, and what it saw."""

    robot: RobotPoseIn
    x: float = Field(description="the person, metres, map frame", allow_inf_nan=False)
    y: float = Field(description="the person, metres, map frame", allow_inf_nan=False)
    probabilities: list[float] = Field(
        min_length=8, max_length=8, description="the eight class probabilities seen from that pose (a frame's orientation.probabilities)"
    )

    @model_validator(mode="after")
    def _probabilities(self) -> SightingIn:
        total = sum(self.probabilities)
        if not all(math.isfinite(p) and p >= 0 for p in self.probabilities) or not 0 < total < math.inf:
            raise ValueError("probabilities must be eight finite numbers ≥ 0 with a positive, finite sum")
        return self


class MapIn(BaseModel):
    """Shaped like ROS ``nav_msgs/OccupancyGrid``'s info and data."""

    resolution: float = Field(gt=0, le=10, description="metres per cell")
    origin: list[float] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3, description="[x, y, yaw] of cell (0, 0)"
    )
    width: int = Field(gt=0, description="cells along x")
    height: int = Field(gt=0, description="cells along y")
    data: list[int] = Field(description="row-major from the origin: 0 free, 100 occupied, −1 unknown")


class PlanIn(BaseModel):
    person: PersonPoseIn | None = Field(None, description="the person's position and facing")
    sightings: list[SightingIn] | None = Field(
        None, min_length=1, max_length=8, description="or: looks at the person from one pose or more, fused (oldest first)"
    )
    robot: RobotPoseIn
    map_id: str | None = Field(None, description="a map stored with PUT /v1/maps/{id}")
    map: MapIn | None = Field(None, description="or an inline map; with neither, open floor")
    robot_radius_m: float | None = Field(None, gt=0, le=2, description="default: the server's robot_radius_m")
    bearings: int = Field(16, ge=16, le=72, description="candidates per ring")

    @model_validator(mode="after")
    def _one_map(self) -> PlanIn:
        if self.map_id is not None and self.map is not None:
            raise ValueError("give map_id or map, not both")
        if (self.person is None) == (self.sightings is None):
            raise ValueError("give person or sightings, not both or neither")
        return self


class Quaternion(BaseModel):
    x: float
    y: float
    z: float
    w: float


class PoseOut(BaseModel):
    """A pose as a Nav2 ``NavigateToPose`` goal takes it."""

    frame_id: str = "map"
    x: float
    y: float
    yaw: float = Field(description="looking at the person")
    quaternion: Quaternion

    @classmethod
    def from_pose(cls, pose: Pose2D, frame_id: str = "map") -> PoseOut:
        return cls(
            frame_id=frame_id,
            x=round(pose.x, 4),
            y=round(pose.y, 4),
            yaw=round(pose.yaw, 5),
            quaternion=Quaternion(**{k: round(v, 6) for k, v in quaternion_from_yaw(pose.yaw).items()}),
        )


class GoalOut(PoseOut):
    """The planner's goal: a pose, and what it scores."""

    score: float
    observed_class: int = Field(description="the class the robot will see from there (0: face on)")
    ring_m: float
    orientation_confidence: float | None = Field(
        None,
        ge=0,
        le=1,
        description="how sure the orientation the goal was planned from is (its confidence); null where the client gave the facing",
    )

    @classmethod
    def from_candidate(cls, c: Candidate, frame_id: str = "map", orientation_confidence: float | None = None) -> GoalOut:
        return cls(
            **PoseOut.from_pose(Pose2D(c.x, c.y, c.yaw), frame_id).model_dump(),
            score=round(c.score, 6),
            observed_class=c.observed_class,
            ring_m=c.ring_m,
            orientation_confidence=orientation_confidence,
        )


class CandidateOut(BaseModel):
    x: float
    y: float
    ring_m: float
    observed_class: int
    score: float
    terms: dict[str, float] = Field(description="orientation, distance, radius, occupancy and line_of_sight; score is their product")


class PlanOut(BaseModel):
    goal: GoalOut | None = Field(description="null when no candidate is reachable with a view of the person")
    reason: str | None = Field(None, description="why there is no goal: no_reachable_candidate, robot_off_map")
    person: dict[str, float] = Field(description="the person the plan used: x, y and facing_yaw (map frame; sightings fused)")
    facing_yaw: float = Field(description="the person's facing yaw the plan used, radians in the map frame")
    second_look: PoseOut | None = Field(
        description="where to look at the person again before driving to the goal: the robot's range, 20–90° round the "
        "person, reachable and in sight (then plan with both sightings); null where there is no such place"
    )
    candidates: list[CandidateOut]
    timings_ms: dict[str, float]

    @classmethod
    def from_plan(cls, plan: Plan, person: Pose2D, second_look: Pose2D | None, elapsed_ms: float) -> PlanOut:
        facing_yaw = round(math.atan2(math.sin(person.yaw), math.cos(person.yaw)), 5)
        return cls(
            goal=GoalOut.from_candidate(plan.goal) if plan.goal else None,
            reason=plan.reason,
            person={"x": round(person.x, 4), "y": round(person.y, 4), "facing_yaw": facing_yaw},
            facing_yaw=facing_yaw,
            second_look=PoseOut.from_pose(second_look) if second_look else None,
            candidates=[
                CandidateOut(
                    x=round(c.x, 4),
                    y=round(c.y, 4),
                    ring_m=c.ring_m,
                    observed_class=c.observed_class,
                    score=round(c.score, 6),
                    terms={
                        "orientation": c.orientation,
                        "distance": round(c.distance, 4),
                        "radius": c.radius,
                        "occupancy": c.occupancy,
                        "line_of_sight": c.line_of_sight,
                    },
                )
                for c in plan.candidates
            ],
            timings_ms={"plan": round(elapsed_ms, 3)},
        )


class MapOut(BaseModel):
    id: str
    resolution: float
    origin: list[float]
    width: int
    height: int
    cells: dict[str, int] = Field(description="how many cells are free, occupied and unknown")

    @classmethod
    def describe(cls, map_id: str, grid: Any) -> MapOut:
        cells = grid.cells
        return cls(
            id=map_id,
            resolution=grid.resolution,
            origin=list(grid.origin),
            width=grid.width,
            height=grid.height,
            cells={"free": int((cells == 0).sum()), "occupied": int((cells >= 50).sum()), "unknown": int((cells < 0).sum())},
        )
