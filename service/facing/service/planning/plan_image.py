"""A picture of a plan for debugging: the map, the person and where they face, the robot, every
candidate coloured by its score (log scale), and the goal."""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.service.planning.grid import OccupancyGrid
from facing.service.planning.planner import Plan, Pose2D

SCALE = 4  # image pixels per map cell, at most; big maps are cropped around the scene


def draw_plan(grid: OccupancyGrid, plan: Plan, person: Pose2D, robot: Pose2D, margin_m: float = 3.0) -> bytes:
    """PNG bytes: the part of the map around the person and the robot."""
    grey = np.full(grid.cells.shape, 127, dtype=np.uint8)
    grey[grid.cells == 0] = 255
    grey[grid.cells >= 50] = 0
    rows, columns = zip(grid.to_cell(person.x, person.y), grid.to_cell(robot.x, robot.y))
    reach = int(margin_m / grid.resolution)
    r0, r1 = max(0, min(rows) - reach), min(grid.height, max(rows) + reach + 1)
    c0, c1 = max(0, min(columns) - reach), min(grid.width, max(columns) + reach + 1)
    window = grey[r0:r1, c0:c1][::-1]  # +y up, as a map is read
    scale = max(1, min(SCALE, 1000 // max(window.shape)))
    image: NDArray[np.uint8] = np.asarray(
        cv2.cvtColor(cv2.resize(window, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST), cv2.COLOR_GRAY2BGR), dtype=np.uint8
    )

    def pixel(x: float, y: float) -> tuple[int, int]:
        r, c = grid.to_cell(x, y)
        return int((c - c0 + 0.5) * scale), int((r1 - 1 - r + 0.5) * scale)

    scores = np.array([c.score for c in plan.candidates]) if plan.candidates else np.zeros(0)
    top = float(scores.max()) if len(scores) and scores.max() > 0 else 1.0
    for c, s in zip(plan.candidates, scores):
        colour = colour_of(s, top)
        cv2.circle(image, pixel(c.x, c.y), max(2, scale), colour, -1 if s > 0 else 1)
    arrow(image, pixel(person.x, person.y), person.yaw, 0.6 / grid.resolution * scale, (200, 60, 0))
    cv2.circle(image, pixel(person.x, person.y), max(3, scale + 1), (200, 60, 0), -1)
    arrow(image, pixel(robot.x, robot.y), robot.yaw, 0.4 / grid.resolution * scale, (0, 140, 0))
    cv2.circle(image, pixel(robot.x, robot.y), max(3, scale + 1), (0, 140, 0), 2)
    if plan.goal is not None:
        cv2.drawMarker(image, pixel(plan.goal.x, plan.goal.y), (0, 0, 255), cv2.MARKER_STAR, 6 * scale, 2)
        arrow(image, pixel(plan.goal.x, plan.goal.y), plan.goal.yaw, 0.4 / grid.resolution * scale, (0, 0, 255))
    return encode_png(image)


def encode_png(image: NDArray[np.uint8]) -> bytes:
    """PNG bytes of a grey or BGR image."""
    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return png.tobytes()


def colour_of(score: float, top: float) -> tuple[int, int, int]:
    """BGR from grey (zero) through yellow to red (the best), on a log scale over five decades."""
    if score <= 0:
        return (160, 160, 160)
    level = float(np.clip(1 + math.log10(score / top) / 5, 0, 1))
    return (0, int(255 * (1 - level)), 255)


def arrow(image: NDArray[np.uint8], start: tuple[int, int], yaw: float, length: float, colour: tuple[int, int, int]) -> None:
    end = (int(start[0] + length * math.cos(yaw)), int(start[1] - length * math.sin(yaw)))  # image y grows down
    cv2.arrowedLine(image, start, end, colour, 2, tipLength=0.3)
