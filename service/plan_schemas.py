"""The JSON shapes of planning: what ``/v1/plan`` and ``/v1/maps`` take and return.

Map frame, ROS REP-103: metres, radians, x forward, y left, yaw counter-clockwise from +x.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, Field, model_validator

from service.planner import Candidate, Plan, quaternion_from_yaw


class PersonPoseIn(BaseModel):
    x: float = Field(description="metres, map frame", allow_inf_nan=False)
    y: float = Field(description="metres, map frame", allow_inf_nan=False)
    facing_yaw: float | None = Field(None, description="where the person faces, radians in the map frame", allow_inf_nan=False)
    orientation_class: int | None = Field(None, ge=0, le=7, description="or: the class the robot observed from its pose")
    angle_deg: float | None = Field(None, description="or: the θ (degrees) the robot observed from its pose", allow_inf_nan=False)

    @model_validator(mode="after")
    def _one_facing(self) -> PersonPoseIn:
        given = [v is not None for v in (self.facing_yaw, self.orientation_class, self.angle_deg)]
        if sum(given) != 1:
            raise ValueError("give exactly one of facing_yaw, orientation_class or angle_deg")
        return self


class RobotPoseIn(BaseModel):
    x: float = Field(description="metres, map frame", allow_inf_nan=False)
    y: float = Field(description="metres, map frame", allow_inf_nan=False)
    yaw: float = Field(0.0, description="radians, map frame", allow_inf_nan=False)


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
    person: PersonPoseIn
    robot: RobotPoseIn
    map_id: str | None = Field(None, description="a map stored with PUT /v1/maps/{id}")
    map: MapIn | None = Field(None, description="or an inline map; with neither, open floor")
    robot_radius_m: float | None = Field(None, gt=0, le=2, description="default: the server's robot_radius_m")
    bearings: int = Field(16, ge=16, le=72, description="candidates per ring")

    @model_validator(mode="after")
    def _one_map(self) -> PlanIn:
        if self.map_id is not None and self.map is not None:
            raise ValueError("give map_id or map, not both")
        return self


class Quaternion(BaseModel):
    x: float
    y: float
    z: float
    w: float


class GoalOut(BaseModel):
    """A pose as a Nav2 ``NavigateToPose`` goal takes it."""

    frame_id: str = "map"
    x: float
    y: float
    yaw: float = Field(description="looking at the person")
    quaternion: Quaternion
    score: float
    observed_class: int = Field(description="the class the robot will see from there (0: face on)")
    ring_m: float

    @classmethod
    def from_candidate(cls, c: Candidate, frame_id: str = "map") -> GoalOut:
        return cls(
            frame_id=frame_id,
            x=round(c.x, 4),
            y=round(c.y, 4),
            yaw=round(c.yaw, 5),
            quaternion=Quaternion(**{k: round(v, 6) for k, v in quaternion_from_yaw(c.yaw).items()}),
            score=round(c.score, 6),
            observed_class=c.observed_class,
            ring_m=c.ring_m,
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
    facing_yaw: float = Field(description="the person's facing yaw the plan used, radians in the map frame")
    candidates: list[CandidateOut]
    timings_ms: dict[str, float]

    @classmethod
    def from_plan(cls, plan: Plan, facing_yaw: float, elapsed_ms: float) -> PlanOut:
        return cls(
            goal=GoalOut.from_candidate(plan.goal) if plan.goal else None,
            reason=plan.reason,
            facing_yaw=round(math.atan2(math.sin(facing_yaw), math.cos(facing_yaw)), 5),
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
