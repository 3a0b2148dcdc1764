"""A person seen in a frame, placed: on the floor, in the map, and where the robot should go.

From the person's box and θ, a camera model gives their floor position in the robot's base frame
(``core.geometry``); the robot's pose puts them in the map; the planner gives the goal that sees
their face and the second look. One call per person, so that the frame's path hands planning a
person and gets back everything planning has to say of them.
"""

from __future__ import annotations

from dataclasses import dataclass

from facing.core.geometry import CameraModel, FloorPosition, person_position
from facing.service.planning.grid import MapError, OccupancyGrid, open_floor
from facing.service.planning.planner import Candidate, Pose2D, person_in_map, plan
from facing.service.planning.second_look import second_viewpoint


@dataclass(frozen=True)
class Placement:
    """Where one person is and where to see them from; each part None where what it needs is not known."""

    position: FloorPosition | None = None  # base frame, from the box's foot point; None without a camera or above the horizon
    in_map: Pose2D | None = None  # the person in the map frame (position and facing yaw), with the robot's pose
    goal: Candidate | None = None  # where to stand to see their face; None: no reachable candidate
    second_look: Pose2D | None = None  # where to look at them again first


NOWHERE = Placement()


def place(
    box: tuple[float, float, float, float],
    theta_deg: float,
    camera: CameraModel | None,
    robot: Pose2D | None,
    grid: OccupancyGrid | None,
    robot_radius_m: float,
    unsure: bool = True,
) -> Placement:
    """The person in ``box`` (pixels) facing ``theta_deg``: a floor position with a camera model, and
    with the robot's pose in the map too, the goal on ``grid`` (None: open floor around robot and
    person) and, where the orientation is ``unsure`` (its confidence below the planner's
    ``second_look_below``), the second look (on the stored map only: open floor has no walls to look past)."""
    position = person_position(camera, box, theta_deg) if camera is not None else None
    if position is None or robot is None:
        return Placement(position)
    target = person_in_map(robot, position.x, position.y, position.facing_yaw)
    if grid is None:
        try:
            grid_or_floor = open_floor([(target.x, target.y), (robot.x, robot.y)])
        except MapError:
            # Farther than an open floor reaches (a foot point just under the horizon puts someone
            # kilometres away): placed on the floor and in the map, with nowhere to plan a goal.
            return Placement(position, target)
    else:
        grid_or_floor = grid
    planned = plan(target, robot, grid_or_floor, robot_radius_m)
    look = second_viewpoint(grid, (target.x, target.y), robot, robot_radius_m) if unsure else None
    return Placement(position, target, planned.goal, look)
