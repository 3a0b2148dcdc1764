"""Where the robot should stand to see a person's face: the paper's repositioning utility.

Candidates lie on rings around the person t (0.5, 1, 1.5 and 2 m) at evenly spaced bearings;
each scores

    U(p) = Orientation(class seen from p) · Distance(p, r) · Radius(|p − t|) · Occupancy(p) · LineOfSight(p, t)

with the paper's Tables IV (orientation) and V (radius) exactly. Two terms differ from the
paper's print, on purpose:

- LineOfSight is 1 when the line from p to the person is free. The paper prints its obstacle
  term the other way round (1 when there IS an obstacle), which would reward hiding behind
  furniture; we implement the intent.
- Distance(p, r) = max over candidates c of |c − r|, minus |p − r|, plus one ring spacing
  (0.5 m). The paper's ``max_r′ |p − r′| − |p − r|`` leaves r′ undefined; read as "the
  farthest candidate from the robot, minus this one", nearer is better, and the added spacing
  keeps the farthest candidate from scoring exactly zero.

Occupancy(p) is 1 when p is reachable from the robot through free space inflated by the
robot's radius (``service.grid.reachable_from``); unknown cells count as blocked. Every term is
a pure function of its inputs, and ``plan`` puts them together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from facing.core.orientation import angle_to_class, wrap_deg
from facing.service.planning.grid import OccupancyGrid, line_of_sight, robot_region

ORIENTATION_MULTIPLIER = {0: 10.0, 1: 1.0, 7: 1.0, 2: 0.1, 6: 0.1, 3: 0.01, 5: 0.01, 4: 0.001}  # the paper's Table IV
RADIUS_MULTIPLIER = {0.5: 0.5, 1.0: 0.8, 1.5: 0.8, 2.0: 1.0}  # the paper's Table V
RINGS_M = tuple(RADIUS_MULTIPLIER)
RING_SPACING_M = 0.5


@dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float = 0.0  # radians, counter-clockwise from +x


@dataclass(frozen=True)
class Candidate:
    x: float
    y: float
    yaw: float  # looking at the person
    ring_m: float
    observed_class: int
    orientation: float
    distance: float
    radius: float
    occupancy: float
    line_of_sight: float

    @property
    def score(self) -> float:
        return self.orientation * self.distance * self.radius * self.occupancy * self.line_of_sight

    @property
    def pose(self) -> Pose2D:
        """Where the robot stands there, and which way it looks: the goal pose."""
        return Pose2D(self.x, self.y, self.yaw)


@dataclass(frozen=True)
class Plan:
    goal: Candidate | None  # None when no candidate scores above zero
    candidates: list[Candidate] = field(default_factory=list)
    reason: str | None = None  # why there is no goal

    @property
    def score(self) -> float:
        return self.goal.score if self.goal else 0.0


def observed_class(candidate: tuple[float, float], person: tuple[float, float], facing_yaw: float) -> int:
    """The class a camera at ``candidate`` would see (orientation.md): the class of the angle from
    (candidate − person) to the person's facing direction; 0 straight in front.

    A candidate exactly on a class boundary (±22.5° off the face, say) gets the class farther
    from the front: the planner counts a view as frontal only when it surely is.
    """
    bearing = math.atan2(candidate[1] - person[1], candidate[0] - person[0])
    relative = float(wrap_deg(math.degrees(facing_yaw - bearing)))
    relative += 1e-6 if 0.0 < relative <= 180.0 else -1e-6 if relative > 180.0 else 0.0
    return int(angle_to_class(relative))


def facing_from_observation(person: tuple[float, float], observer: tuple[float, float], theta_deg: float) -> float:
    """The person's facing yaw in the map frame from θ seen by a camera at ``observer``:
    ψ = β + θ, β the bearing from the person to the camera (orientation.md)."""
    bearing = math.atan2(observer[1] - person[1], observer[0] - person[0])
    return float(np.radians(wrap_deg(math.degrees(bearing) + theta_deg)))


def orientation_term(observed: int) -> float:
    return ORIENTATION_MULTIPLIER[observed % 8]


def radius_term(ring_m: float) -> float:
    return RADIUS_MULTIPLIER[ring_m]


def distance_terms(candidates: list[tuple[float, float]], robot: tuple[float, float]) -> list[float]:
    """max over candidates of |c − r|, minus |p − r|, plus one ring spacing: nearer is better, none is zero."""
    distances = [math.hypot(x - robot[0], y - robot[1]) for x, y in candidates]
    farthest = max(distances, default=0.0)
    return [farthest - d + RING_SPACING_M for d in distances]


def candidate_positions(
    person: tuple[float, float], facing_yaw: float, bearings: int, rings: tuple[float, ...] = RINGS_M
) -> list[tuple[float, float, float]]:
    """(x, y, ring) on each ring at ``bearings`` evenly spaced bearings, the first straight in front."""
    angles = [facing_yaw + 2 * math.pi * k / bearings for k in range(bearings)]
    return [(person[0] + ring * math.cos(a), person[1] + ring * math.sin(a), ring) for ring in rings for a in angles]


def plan(
    person: Pose2D,
    robot: Pose2D,
    grid: OccupancyGrid,
    robot_radius_m: float = 0.3,
    bearings: int = 16,
) -> Plan:
    """Score every candidate around ``person`` (``yaw`` = where they face) for a robot at ``robot``."""
    if bearings < 16:
        raise ValueError("use at least 16 bearings")
    positions = candidate_positions((person.x, person.y), person.yaw, bearings)
    robot_row, robot_column = grid.to_cell(robot.x, robot.y)
    if not grid.contains(robot_row, robot_column):
        return Plan(None, [], "robot_off_map")
    regions = grid.free_regions(robot_radius_m)
    region = robot_region(grid, robot_row, robot_column, robot_radius_m)
    blocked = grid.blocked()
    distance = distance_terms([(x, y) for x, y, _ in positions], (robot.x, robot.y))
    candidates = []
    for (x, y, ring), d in zip(positions, distance):
        row, column = grid.to_cell(x, y)
        occupancy = 1.0 if region and grid.contains(row, column) and regions[row, column] == region else 0.0
        sight = 1.0 if line_of_sight(grid, blocked, (x, y), (person.x, person.y)) else 0.0
        seen = observed_class((x, y), (person.x, person.y), person.yaw)
        yaw = math.atan2(person.y - y, person.x - x)
        candidates.append(Candidate(x, y, yaw, ring, seen, orientation_term(seen), d, radius_term(ring), occupancy, sight))
    best = max(candidates, key=lambda c: c.score)
    if best.score <= 0.0:
        return Plan(None, candidates, "no_reachable_candidate")
    return Plan(best, candidates)


def quaternion_from_yaw(yaw: float) -> dict[str, float]:
    """A rotation about +z, as geometry_msgs/Quaternion."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def person_in_map(robot: Pose2D, x_base: float, y_base: float, facing_base: float) -> Pose2D:
    """A person's pose in the map frame from their pose in the robot's base frame."""
    c, s = math.cos(robot.yaw), math.sin(robot.yaw)
    return Pose2D(robot.x + c * x_base - s * y_base, robot.y + s * x_base + c * y_base, facing_base + robot.yaw)
