"""Looking twice: a second viewpoint beside the first, and the fusion of what both saw.

One look at a person leaves the robot unsure exactly where the face is: the net and the
keypoints swap front and back now and then, and a class off by one sends the robot to a goal
that sees the face from just past 45°. Their errors depend on the view, so a second look from
a bearing 20–90° round the person (45° where the map allows), at the same range (the whole body stays in the camera's
view, which a look from the close goal does not give), is evidence the first did not have.

Each sighting holds the eight class probabilities as seen from its own bearing. Seen from a
viewer whose bearing from the person is β′ instead of β, the same facing shows θ′ = θ + β − β′
(orientation.md: ψ = β + θ), so one sighting's probabilities move by (β − β′)/45° classes,
interpolated linearly between neighbours, before they multiply the other's: independent
evidence about one facing. The product's circular mean is the facing the planner uses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facing.core.orientation import angle_from_probabilities
from facing.service.planning.grid import OccupancyGrid, line_of_sight, robot_region
from facing.service.planning.planner import Pose2D

# Tried in this order; the first reachable one in sight wins. 45° first: far enough round for the
# view to differ, near enough for the same side of the person to show. On the simulated home's
# tuning seeds (1, 11, 12) the wider turns find a viewpoint for 90 % of the people found, against
# 83 % with 30–60° alone, and the face is seen after the move in 3 more of 790 trials.
TURNS_DEG = (45.0, -45.0, 30.0, -30.0, 60.0, -60.0, 20.0, -20.0, 75.0, -75.0, 90.0, -90.0)


@dataclass(frozen=True)
class Sighting:
    """One look at a person: where the camera was, where it put the person (map frame, metres),
    and the eight class probabilities it saw."""

    observer: tuple[float, float]
    person: tuple[float, float]
    probabilities: NDArray[np.float64]

    @property
    def bearing(self) -> float:
        """From the person to the camera, radians in the map frame."""
        return math.atan2(self.observer[1] - self.person[1], self.observer[0] - self.person[0])


def rotate_probabilities(probabilities: NDArray[np.floating], shift_deg: float) -> NDArray[np.float64]:
    """Class probabilities of θ re-expressed for θ + ``shift_deg``: class k takes the probability
    of the (fractional) class k − shift/45°, interpolated linearly between its neighbours."""
    shift = shift_deg / 45.0
    source = (np.arange(8) - shift) % 8
    lower = np.floor(source).astype(int) % 8
    weight = source - np.floor(source)
    p = np.asarray(probabilities, dtype=np.float64)
    return np.asarray(p[lower] * (1 - weight) + p[(lower + 1) % 8] * weight, dtype=np.float64)


def fuse_sightings(sightings: Sequence[Sighting]) -> tuple[tuple[float, float], float, NDArray[np.float64]]:
    """The person's position (the mean of the sightings'), facing yaw (radians, map frame) and the
    fused probabilities as the last sighting's camera would see them."""
    if not sightings:
        raise ValueError("fuse at least one sighting")
    last = sightings[-1]
    fused = np.ones(8)
    for s in sightings:  # each normalised first, so that no scale a client sends can overflow the product
        fused *= rotate_probabilities(s.probabilities / np.sum(s.probabilities), math.degrees(s.bearing - last.bearing))
    if not fused.sum() > 0:  # the looks contradict each other outright: trust the last
        fused = np.asarray(last.probabilities, dtype=np.float64)
    fused = fused / fused.sum()
    x = float(np.mean([s.person[0] for s in sightings]))
    y = float(np.mean([s.person[1] for s in sightings]))
    theta = float(angle_from_probabilities(fused[None])[0])
    facing = last.bearing + math.radians(theta)
    return (x, y), math.atan2(math.sin(facing), math.cos(facing)), fused


def second_viewpoint(
    grid: OccupancyGrid | None,
    person: tuple[float, float],
    robot: Pose2D,
    robot_radius_m: float,
    turns_deg: Sequence[float] = TURNS_DEG,
) -> Pose2D | None:
    """Where to look from again: the robot's range from the person, its bearing turned by the
    first of ``turns_deg`` that lands in the robot's free region with a clear line to the person;
    facing the person. None where no turn does. With no map (``grid`` None: open floor) the
    first turn is free, and no grid as wide as the robot's range is made to say so."""
    distance = math.hypot(robot.x - person[0], robot.y - person[1])
    bearing = math.atan2(robot.y - person[1], robot.x - person[0])

    def turned(turn_deg: float) -> Pose2D:
        b = bearing + math.radians(turn_deg)
        x, y = person[0] + distance * math.cos(b), person[1] + distance * math.sin(b)
        return Pose2D(x, y, math.atan2(person[1] - y, person[0] - x))

    if grid is None:
        return turned(turns_deg[0]) if turns_deg else None
    region = robot_region(grid, *grid.to_cell(robot.x, robot.y), robot_radius_m)
    if not region:
        return None
    regions = grid.free_regions(robot_radius_m)
    blocked = grid.blocked()
    for turn in turns_deg:
        pose = turned(turn)
        row, column = grid.to_cell(pose.x, pose.y)
        if grid.contains(row, column) and regions[row, column] == region and line_of_sight(grid, blocked, (pose.x, pose.y), person):
            return pose
    return None
