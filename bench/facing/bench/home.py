"""A simulated home (the paper's Figure 6 in software): does the robot end up seeing the face?

    python -m facing.bench.home                      # 200 trials, writes docs/home.md and docs/home/
    python -m facing.bench.home --trials 20 --out /tmp/home

Each trial puts a synthetic person (the renderer of ``facing synth``) at a random free place
in a 10 × 8 m home with rooms and furniture (rendered as boxes: walls, a sofa, tables, a bed), facing a random way, and the robot at a random
reachable place 2.5–5 m away that sees them. The robot's camera view is rendered and run
through the service's own pipeline: MoveNet detection, the bundled ONNX classifier with the
keypoints weighed in, the floor position from the camera model, and the planner on the home's
map (HOG, and MoveNet without its keypoints, run on the same trials for comparison). The robot drives to the
goal along a shortest collision-free path on the inflated grid, and the view is rendered again.
Success: the person's true θ seen from the goal is within ±45° of face on.

Why the robot looks twice (measured on tuning seeds, not in a report's run, so it is said here and
not in the report): looking again from the goal and planning again did not help, since from
0.5–2 m the camera cuts the person off at the knees or the head (seed 1, before the second look
existed: 85 % of faces seen after up to three moves against 86 % after one); a third look, further
round still, moved the faces seen on each of the seeds 1, 11 and 12 (790 trials) by at most one.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

# The one measuring module that imports render: its own command writes its page (render takes
# what it states of this module's settings from write_report, so no import runs back).
from facing.bench import render
from facing.core.boxes import iou_matrix
from facing.core.classifier import OrientationClassifier
from facing.core.geometry import CameraModel
from facing.core.metrics import class_distance
from facing.core.orientation import angle_to_class, wrap_deg
from facing.service.config.settings import Settings, environment, load_settings
from facing.service.frames.networks import detector_for
from facing.service.frames.perceiver import Perceiver, Surroundings
from facing.service.perception.detectors.base import Detector
from facing.service.perception.keypoint_orientation import REFINED_KAPPA
from facing.service.planning.grid import OCCUPIED, OccupancyGrid, line_of_sight, robot_region
from facing.service.planning.plan_image import draw_plan
from facing.service.planning.planner import Pose2D, person_in_map, plan
from facing.service.planning.second_look import Sighting, fuse_sightings, second_viewpoint

REPO = Path(__file__).resolve().parents[3]
WIDTH, HEIGHT = 640, 480
FOV_Y_DEG = 60.0
CAMERA = CameraModel(
    fx=HEIGHT / 2 / math.tan(math.radians(FOV_Y_DEG / 2)),
    fy=HEIGHT / 2 / math.tan(math.radians(FOV_Y_DEG / 2)),
    cx=WIDTH / 2,
    cy=HEIGHT / 2,
    height_m=1.0,
    pitch_rad=0.03,
)
ROBOT_RADIUS_M = 0.3
# People here are 120–330 px tall, so HOG runs the service's detector with its settings for close
# range (INDOOR_HOG, as environment variables in the report): the whole pyramid from 1×, a lower SVM threshold. On 100 trials
# of seed 1 (the report's are seed 0) it finds 70 people in 47 ms a frame; a −0.8 threshold,
# colour or a 1.2× upscale find 69–76, within the noise of 100 trials, at up to 1.7× the time.
INDOOR_HOG = {"detectors": {"default": "hog", "hog": {"upscale": 1.0, "scale_step": 1.05, "levels": 64, "hit_threshold": -0.5}}}
# A robot cares about the nearest few, and weighs their refined keypoints in at the κ that fits
# them (service.keypoint_orientation).
ROBOT_MOVENET = {"detectors": {"default": "movenet", "movenet": {"refine_people": 2}}, "landmarks": {"keypoint_kappa": REFINED_KAPPA}}
ROBOT_ENV = environment(ROBOT_MOVENET)
FOUND = "persons found (a detection at IoU ≥ 0.5 with the true box)"


@dataclass(frozen=True)
class Box:
    """A wall or a piece of furniture: a rectangle on the floor plan with a height and a colour."""

    x0: float
    y0: float
    x1: float
    y1: float
    height: float
    colour: tuple[float, float, float]


WALL = (0.85, 0.82, 0.74)
# 10 × 8 m: a living room (x < 6), a kitchen (x > 6, y < 4) and a bedroom (x > 6, y > 4); walls
# 10 cm thick with doors at y 1.2–2.2 and 5.6–6.6 (x = 6) and x 7.4–8.4 (y = 4).
HOME: list[Box] = [
    Box(0, 0, 10, 0.1, 2.5, WALL),
    Box(0, 7.9, 10, 8, 2.5, WALL),
    Box(0, 0, 0.1, 8, 2.5, WALL),
    Box(9.9, 0, 10, 8, 2.5, WALL),
    Box(5.95, 0, 6.05, 1.2, 2.5, WALL),
    Box(5.95, 2.2, 6.05, 5.6, 2.5, WALL),
    Box(5.95, 6.6, 6.05, 8, 2.5, WALL),
    Box(6.05, 3.95, 7.4, 4.05, 2.5, WALL),
    Box(8.4, 3.95, 9.9, 4.05, 2.5, WALL),
    Box(0.6, 6.9, 3.0, 7.7, 0.85, (0.35, 0.3, 0.45)),  # sofa
    Box(3.4, 2.4, 4.6, 3.4, 0.75, (0.55, 0.38, 0.22)),  # dining table
    Box(0.1, 0.1, 1.5, 0.6, 0.8, (0.45, 0.3, 0.2)),  # sideboard
    Box(6.05, 0.1, 9.9, 0.7, 0.9, (0.8, 0.8, 0.78)),  # kitchen counter
    Box(8.6, 1.6, 9.4, 2.6, 0.75, (0.6, 0.45, 0.3)),  # kitchen table
    Box(7.6, 5.6, 9.9, 7.9, 0.55, (0.7, 0.7, 0.85)),  # bed
    Box(6.05, 7.3, 7.2, 7.9, 2.0, (0.5, 0.35, 0.25)),  # wardrobe
]
FLOOR = Box(0, 0, 10, 8, 0.0, (0.62, 0.55, 0.45))


def home_map(resolution: float = 0.05) -> OccupancyGrid:
    """The floor plan of ``HOME`` as an occupancy grid: every box's footprint is occupied."""
    cells = np.zeros((int(8 / resolution), int(10 / resolution)), dtype=np.int8)
    for b in HOME:
        rows = slice(int(round(b.y0 / resolution)), int(round(b.y1 / resolution)))
        columns = slice(int(round(b.x0 / resolution)), int(round(b.x1 / resolution)))
        cells[rows, columns] = OCCUPIED
    return OccupancyGrid(resolution, (0.0, 0.0, 0.0), cells)


@dataclass(frozen=True)
class Trial:
    person: Pose2D  # the truth
    robot: Pose2D


def true_theta(viewer: tuple[float, float], person: Pose2D) -> float:
    """θ that a camera at ``viewer`` sees (orientation.md): angle from (viewer − person) to the facing."""
    bearing = math.atan2(viewer[1] - person.y, viewer[0] - person.x)
    return float(wrap_deg(math.degrees(person.yaw - bearing)))


def sample_trial(grid: OccupancyGrid, rng: np.random.Generator) -> Trial:
    regions = grid.free_regions(ROBOT_RADIUS_M)
    person_ok = grid.free_regions(0.35) > 0
    rows, columns = np.nonzero(person_ok)
    while True:
        k = rng.integers(len(rows))
        px, py = grid.to_point(int(rows[k]), int(columns[k]))
        distance, bearing = rng.uniform(2.5, 5.0), rng.uniform(-math.pi, math.pi)
        rx, ry = px + distance * math.cos(bearing), py + distance * math.sin(bearing)
        r, c = grid.to_cell(rx, ry)
        if not grid.contains(r, c) or regions[r, c] == 0:
            continue
        if not line_of_sight(grid, grid.blocked(), (rx, ry), (px, py)):
            continue
        return Trial(Pose2D(px, py, float(rng.uniform(-math.pi, math.pi))), Pose2D(rx, ry, math.atan2(py - ry, px - rx)))


def shortest_path(grid: OccupancyGrid, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """Breadth-first search over the robot's free region (8-connected moves that do not cut corners)."""
    label = robot_region(grid, *start, ROBOT_RADIUS_M)
    free = grid.free_regions(ROBOT_RADIUS_M) == label
    free[start] = True
    previous: dict[tuple[int, int], tuple[int, int]] = {start: start}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            path = [cell]
            while path[-1] != start:
                path.append(previous[path[-1]])
            return path[::-1]
        r, c = cell
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
            nxt = (r + dr, c + dc)
            if nxt in previous or not grid.contains(*nxt) or not free[nxt]:
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            previous[nxt] = cell
            queue.append(nxt)
    return None


class Scene:
    """The synthetic-people renderer set up for a robot's 640×480 camera."""

    def __init__(self) -> None:
        from facing.model.synth.body import body_model
        from facing.model.synth.generate import load_backgrounds
        from facing.model.synth.render import Renderer

        self.body = body_model()
        self.renderer = Renderer(WIDTH, HEIGHT, self.body.faces, int(self.body.model.template_vertices.shape[0]))
        self.backgrounds = [cv2.resize(b, (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA) for b in load_backgrounds()]

    def person(self, rng: np.random.Generator) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        from facing.model.synth.appearance import vertex_colours
        from facing.model.synth.generate import sample_phenotypes
        from facing.model.synth.poses import sample_pose
        from facing.model.synth.style import DEFAULT_STYLE, STYLES

        style = STYLES[DEFAULT_STYLE]
        name, pose = sample_pose(rng, style)
        while name.startswith("sit"):  # no chairs in this scene
            name, pose = sample_pose(rng, style)
        posed = self.body.pose(sample_phenotypes(rng, self.body.phenotype_labels)[None], [pose])
        vertices = posed.vertices[0].copy()
        vertices[:, 2] -= vertices[:, 2].min()  # feet on the floor
        return vertices, vertex_colours(self.body, rng, style)

    def _render(
        self, body: tuple[NDArray[np.float32], NDArray[np.float32]], person: Pose2D, robot: Pose2D, with_home: bool
    ) -> NDArray[np.uint8]:
        """RGBA from the robot's camera. The body faces −y in its own frame; the camera and the
        home's furniture are placed in that frame."""
        from facing.model.synth.camera import Camera

        turn = -(person.yaw + math.pi / 2)  # map frame → body frame (its facing −y is the person's yaw)
        c, s = math.cos(turn), math.sin(turn)

        def local(x: float, y: float) -> NDArray[np.float64]:
            dx, dy = x - person.x, y - person.y
            return np.array([c * dx - s * dy, s * dx + c * dy])

        eye_xy = local(robot.x, robot.y)
        ahead = local(robot.x + math.cos(robot.yaw), robot.y + math.sin(robot.yaw)) - eye_xy
        eye = np.array([*eye_xy, CAMERA.height_m])
        target = eye + np.array([*(ahead * math.cos(CAMERA.pitch_rad)), -math.sin(CAMERA.pitch_rad)])
        camera = Camera(eye=eye, target=target, fov_y_deg=FOV_Y_DEG, roll_deg=0.0, width=WIDTH, height=HEIGHT)
        props = [room_prop(b, local, math.degrees(turn)) for b in [*HOME, FLOOR]] if with_home else []
        rgba: NDArray[np.uint8] = self.renderer.render(body[0], body[1], camera, np.array([0.3, -0.5, 1.0]), np.ones(3), 0.45, props)
        return rgba

    def _composite(self, rgba: NDArray[np.uint8], background: int) -> NDArray[np.uint8]:
        alpha = rgba[..., 3:4].astype(np.float32) / 255.0  # where nothing is drawn (above the walls): a photograph
        return np.asarray(rgba[..., :3] * alpha + self.backgrounds[background] * (1 - alpha), dtype=np.uint8)

    def view(
        self, body: tuple[NDArray[np.float32], NDArray[np.float32]], person: Pose2D, robot: Pose2D, background: int
    ) -> NDArray[np.uint8]:
        """The robot camera's RGB image of the person in the home."""
        return self._composite(self._render(body, person, robot, with_home=True), background)

    def person_box(
        self, body: tuple[NDArray[np.float32], NDArray[np.float32]], person: Pose2D, robot: Pose2D
    ) -> NDArray[np.float64] | None:
        """The person's tight box [x, y, w, h] in that image (the body rendered alone), or None
        where none of them is in view."""
        return box_of(self._render(body, person, robot, with_home=False)[..., 3] > 0)

    def observe(self, body: tuple[NDArray[np.float32], NDArray[np.float32]], person: Pose2D, robot: Pose2D, background: int) -> Shot:
        """The view with its truth: the person's box (the body rendered alone) and the share of
        the body's pixels that furniture and walls leave in view (where the view differs from the
        same view with the body moved out of it)."""
        rgba = self._render(body, person, robot, with_home=True)
        image = self._composite(rgba, background)
        alone = self._render(body, person, robot, with_home=False)[..., 3] > 0
        if not alone.any():
            return Shot(image, None, 0.0)
        sunk = (body[0] - np.array([0.0, 0.0, 1000.0], dtype=np.float32), body[1])
        without = self._render(sunk, person, robot, with_home=True)[..., :3].astype(np.int16)
        shown = np.abs(rgba[..., :3].astype(np.int16) - without).max(axis=2) > 0
        return Shot(image, box_of(alone), float((shown & alone).sum() / alone.sum()))

    def visible_fraction(self, body: tuple[NDArray[np.float32], NDArray[np.float32]], person: Pose2D, robot: Pose2D) -> float:
        return self.observe(body, person, robot, background=0).visible_fraction


@dataclass(frozen=True)
class Shot:
    """One rendered view and what is true of it."""

    image: NDArray[np.uint8]
    person_box: NDArray[np.float64] | None  # tight [x, y, w, h]; None where the body is out of view
    visible_fraction: float


def box_of(mask: NDArray[np.bool_]) -> NDArray[np.float64] | None:
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return np.array([xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1], dtype=np.float64)


def room_prop(box: Box, local: Any, yaw_deg: float) -> Any:
    """A box of the home as a renderer prop in the person's body frame (the floor a thin slab under z = 0)."""
    from facing.model.synth.render import Prop

    centre = local((box.x0 + box.x1) / 2, (box.y0 + box.y1) / 2)
    height = box.height if box.height > 0 else 0.02
    z = height / 2 if box.height > 0 else -0.01
    return Prop((float(centre[0]), float(centre[1]), z), (box.x1 - box.x0, box.y1 - box.y0, height), box.colour, yaw_deg)


@dataclass(frozen=True)
class Look:
    """What the robot makes of one camera view: the person as it believes them, or None."""

    image: NDArray[np.uint8]
    theta_estimate: float | None  # the net's continuous θ for the box taken to be the person
    estimate: Pose2D | None  # the person in the map, from the box's floor point and θ
    probabilities: NDArray[np.float64] | None = None  # the eight class probabilities behind θ

    def sighting(self, robot: Pose2D) -> Sighting | None:
        if self.estimate is None or self.probabilities is None:
            return None
        return Sighting((robot.x, robot.y), (self.estimate.x, self.estimate.y), self.probabilities)


@dataclass(frozen=True)
class Sight:
    """What a robot sees with: the service's perception path (classifier, detector, the keypoints'
    weight); and whether it looks a second time from beside its first view before it plans."""

    name: str
    perceiver: Perceiver
    second_look: bool = False


def look(shot: Shot, robot: Pose2D, sight: Sight) -> Look:
    """Run the service's pipeline on the robot's view.

    A detection is the person where it overlaps their true box (the body rendered alone) at
    IoU ≥ 0.5, as detection benchmarks count; of several, the robot acts on the most confident.
    Boxes on furniture are not the person, whatever class they get."""
    image, truth = shot.image, shot.person_box
    perception = sight.perceiver.perceive(image, Surroundings(camera=CAMERA))
    boxes = np.array([seen.person.box for seen in perception.persons], dtype=np.float64).reshape(-1, 4)
    overlaps = iou_matrix(boxes, truth[None]) if truth is not None else np.zeros((len(boxes), 1))
    candidates = [seen for seen, overlap in zip(perception.persons, overlaps[:, 0]) if overlap >= 0.5]
    if not candidates:
        return Look(image, None, None)
    seen = max(candidates, key=lambda s: s.person.score or 0.0)
    theta_estimate = seen.person.orientation.continuous_deg
    probabilities = np.array(seen.person.orientation.probabilities, dtype=np.float64)
    if seen.position is None:
        return Look(image, theta_estimate, None, probabilities)
    located = seen.position
    return Look(image, theta_estimate, person_in_map(robot, located.x, located.y, located.facing_yaw), probabilities)


def is_face_on(theta_deg: float) -> bool:
    return min(theta_deg, 360 - theta_deg) <= 45


def drive(grid: OccupancyGrid, start: Pose2D, goal: tuple[float, float]) -> list[tuple[int, int]] | None:
    return shortest_path(grid, grid.to_cell(start.x, start.y), grid.to_cell(*goal))


def run_trial(trial: Trial, scene: Scene, grid: OccupancyGrid, sight: Sight, rng: np.random.Generator) -> dict[str, Any]:
    """One trial: look (twice, for a robot that does: from the second viewpoint the planner
    offers, then fusing both sightings), plan, drive, look again. A robot that finds no one, or
    gets no goal, stays where it is and keeps the view it has there."""
    body = scene.person(rng)
    background = int(rng.integers(len(scene.backgrounds)))
    theta_before = true_theta((trial.robot.x, trial.robot.y), trial.person)
    outcome: dict[str, Any] = {"theta_before": round(theta_before, 1), "face_before": is_face_on(theta_before), "moved": False}
    # Is there a reachable candidate that sees the face, knowing the true facing?
    oracle = plan(trial.person, trial.robot, grid, ROBOT_RADIUS_M)
    outcome["frontal_exists"] = oracle.goal is not None and oracle.goal.observed_class == 0

    shot = scene.observe(body, trial.person, trial.robot, background)
    outcome["visible_fraction"] = round(shot.visible_fraction, 3)
    seen = look(shot, trial.robot, sight)
    first = seen.sighting(trial.robot)
    if seen.theta_estimate is None or seen.estimate is None or first is None:
        return {**outcome, "face_after": outcome["face_before"], "result": "missed detection", "images": (seen.image, None, None)}
    outcome["theta_estimate"] = seen.theta_estimate
    outcome["class_error"] = int(class_distance(angle_to_class(seen.theta_estimate), angle_to_class(theta_before)))
    outcome["position_error_m"] = round(math.hypot(seen.estimate.x - trial.person.x, seen.estimate.y - trial.person.y), 3)
    here, estimate, legs = trial.robot, seen.estimate, []
    viewpoint = second_viewpoint(grid, (estimate.x, estimate.y), here, ROBOT_RADIUS_M) if sight.second_look else None
    leg = drive(grid, here, (viewpoint.x, viewpoint.y)) if viewpoint else None
    outcome["second_look"] = leg is not None
    if viewpoint is not None and leg is not None:
        here, legs = viewpoint, [leg]
        again = look(scene.observe(body, trial.person, here, background), here, sight).sighting(here)
        if again is not None:
            (x, y), facing, _ = fuse_sightings([first, again])
            estimate = Pose2D(x, y, facing)
    theta_here = true_theta((here.x, here.y), trial.person)
    stay = is_face_on(theta_here)
    theta_planned = true_theta((here.x, here.y), estimate)  # θ as the robot believes it sees it from here
    outcome["planned_class_error"] = int(class_distance(angle_to_class(theta_planned), angle_to_class(theta_here)))
    result = plan(estimate, here, grid, ROBOT_RADIUS_M)
    if result.goal is None:
        return {**outcome, "face_after": stay, "result": "no reachable candidate", "images": (seen.image, None, None)}
    path = drive(grid, here, (result.goal.x, result.goal.y))
    goal_cell = grid.to_cell(result.goal.x, result.goal.y)
    legs = [*legs, path] if path is not None else legs
    outcome["goal_reachable"] = path is not None
    outcome["path_collision_free"] = path is not None and all(
        grid.free_regions(ROBOT_RADIUS_M)[cell] > 0 for leg in legs for cell in leg[1:]
    )
    outcome["goal_in_obstacle"] = bool(grid.blocked()[goal_cell])
    outcome["path_m"] = round(sum(len(leg) for leg in legs) * grid.resolution, 2) if path else None
    if path is None:  # a real robot could not get there; it stays
        return {**outcome, "face_after": stay, "result": "goal unreachable", "images": (seen.image, None, None)}
    goal = Pose2D(result.goal.x, result.goal.y, result.goal.yaw)
    theta_after = true_theta((goal.x, goal.y), trial.person)
    outcome.update(moved=True, theta_after=round(theta_after, 1), face_after=is_face_on(theta_after))
    if outcome["face_after"]:
        outcome["result"] = "face seen"
    elif outcome["planned_class_error"] > 1:
        outcome["result"] = "wrong class"
    elif not outcome["frontal_exists"]:
        outcome["result"] = "no reachable frontal candidate"
    else:
        outcome["result"] = "position or angle error"
    after_image = scene.view(body, trial.person, goal, background)
    return {**outcome, "images": (seen.image, after_image, draw_plan(grid, result, estimate, here))}


def planning_speed(repeats: int = 50) -> dict[str, float]:
    """Milliseconds to plan on a 400×400 grid, in a warm process as a running server is: the
    first plan on a new map (which finds its free regions; median over new maps) and the median
    of later ones (a stored map keeps them)."""
    from facing.service.planning.grid import open_floor

    rng = np.random.default_rng(0)

    def new_map() -> OccupancyGrid:
        return open_floor([(0.0, 0.0)], margin_m=10.0, resolution=0.05)  # 400 × 400 cells

    plan(Pose2D(0.0, 0.0, 0.0), Pose2D(-3.0, 1.0), new_map(), ROBOT_RADIUS_M)  # imports and first calls
    first = []
    for _ in range(30):
        grid = new_map()
        started = time.perf_counter()
        plan(Pose2D(0.0, 0.0, 0.0), Pose2D(-3.0, 1.0), grid, ROBOT_RADIUS_M)
        first.append((time.perf_counter() - started) * 1000)
    first_ms = float(np.median(first))
    times = []
    for _ in range(repeats):
        px, py, rx, ry = (float(v) for v in rng.uniform(-5, 5, 4))
        person = Pose2D(px, py, float(rng.uniform(-math.pi, math.pi)))
        robot = Pose2D(1.6 * rx, 1.6 * ry)
        started = time.perf_counter()
        plan(person, robot, grid, ROBOT_RADIUS_M)
        times.append((time.perf_counter() - started) * 1000)
    return {
        "plan on a 400×400 grid, first on a new map, median (ms)": round(first_ms, 2),
        "plan on a 400×400 grid, stored map, median (ms)": round(float(np.median(times)), 2),
    }


def summarise(outcomes: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(outcomes)
    frontal = [o for o in outcomes if o["frontal_exists"]]
    planned = [o for o in outcomes if "goal_reachable" in o]
    found = [o for o in outcomes if "class_error" in o]

    def share(among: list[dict[str, Any]], key: str = "face_after") -> float:
        return round(float(sum(o[key] for o in among)) / max(len(among), 1), 3)

    return {
        "trials": n,
        "face visible before": share(outcomes, "face_before"),
        "face visible after": share(outcomes),
        "trials where a reachable frontal candidate exists": len(frontal),
        "face visible after, among those": share(frontal),
        "goals planned": len(planned),
        "goals reachable": sum(o["goal_reachable"] for o in planned),
        "paths collision-free": sum(o["path_collision_free"] for o in planned),
        "goals inside obstacles": sum(o["goal_in_obstacle"] for o in planned),
        FOUND: len(found),
        "missed with at least 90 % of the body in view": sum(
            o["result"] == "missed detection" and o["visible_fraction"] >= 0.9 for o in outcomes
        ),
        "classified within one class, of those found": round(sum(o["class_error"] <= 1 for o in found) / max(len(found), 1), 3),
        "second looks taken, of those found": sum(o.get("second_look", False) for o in found),
        "planned within one class, of those found (after the second look, where taken)": round(
            sum(o["planned_class_error"] <= 1 for o in found) / max(len(found), 1), 3
        ),
        "face visible after, of those found": share(found),
        "face visible after, of those found with a reachable frontal candidate": share([o for o in found if o["frontal_exists"]]),
        "outcomes": dict(Counter(o["result"] for o in outcomes).most_common()),
    }


def write_report(
    summary: dict[str, Any],
    comparison: list[dict[str, Any]],
    seeds: list[int],
    seed: int,
    outcomes: list[dict[str, Any]],
    out: Path,
    command: str,
    seconds: float,
) -> None:
    """``home.md``, its example images in ``home/`` and ``home.json`` under ``out``."""
    images_dir = out / "home"
    images_dir.mkdir(parents=True, exist_ok=True)
    for stale in images_dir.glob("trial*"):  # an earlier run's examples
        stale.unlink()
    examples: list[int] = []
    for i, o in enumerate(outcomes):
        before, after, plan_png = o["images"]
        if after is None or len(examples) >= 4 or (examples and o["result"] == outcomes[examples[-1]]["result"]):
            continue
        cv2.imwrite(str(images_dir / f"trial{i:03d}-before.jpg"), cv2.cvtColor(before, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(images_dir / f"trial{i:03d}-after.jpg"), cv2.cvtColor(after, cv2.COLOR_RGB2BGR))
        (images_dir / f"trial{i:03d}-plan.png").write_bytes(plan_png)
        examples.append(i)
    trials = [{k: v for k, v in o.items() if k != "images"} for o in outcomes]
    setup = {"keypoint_kappa": REFINED_KAPPA, "robot_env": ROBOT_ENV, "robot_radius_m": ROBOT_RADIUS_M, "hog_env": environment(INDOOR_HOG)}
    run = {"command": command, "seconds": seconds, "seed": seed, "seeds": seeds, "summary": summary, "comparison": comparison}
    run |= {"outcomes": trials, "examples": examples, "setup": setup}
    # The real people's numbers beside these come from the benchmarks' own record.
    recorded = json.loads((REPO / "docs" / "benchmarks.json").read_text()).get("eyelevel", [])
    (out / "home.md").write_text(render.home_markdown(run, recorded))
    (out / "home.json").write_text(json.dumps({"summary": summary, "trials": trials}, indent=1))


def perceptions(settings: Settings, names: list[str]) -> list[Sight]:
    """The robots to compare, by name: MoveNet with each person's keypoints found again on their
    own crop and weighed in (``FACING_DETECTORS__DEFAULT=movenet FACING_DETECTORS__MOVENET__REFINE_PEOPLE=2
    FACING_LANDMARKS__KEYPOINT_KAPPA=6``), looking twice (the plan's ``second_look``) or once; the same at
    the service's default κ, MoveNet with the whole frame's keypoints, MoveNet's boxes alone, and
    HOG at close range: all of these look once."""
    classifier = OrientationClassifier.load(settings.server.model_path, settings.server.onnx())
    movenet = detector_for(settings.changed({"detectors": {"default": "movenet"}}))
    refining = detector_for(settings.changed(ROBOT_MOVENET))

    def sight(name: str, detector: Detector, kappa: float, second_look: bool = False) -> Sight:
        return Sight(name, Perceiver(classifier, detector, kappa, ROBOT_RADIUS_M), second_look)

    refined = f"MoveNet, keypoints refined on each person's crop (κ = {REFINED_KAPPA:g})"
    made = {
        "movenet": sight(f"{refined}, two looks", refining, REFINED_KAPPA, second_look=True),
        "movenet-one-look": sight(f"{refined}, one look", refining, REFINED_KAPPA),
        "movenet-kappa2": sight(
            f"MoveNet, keypoints refined on each person's crop (κ = {settings.landmarks.keypoint_kappa:g})",
            refining,
            settings.landmarks.keypoint_kappa,
        ),
        "movenet-frame": sight(
            f"MoveNet, keypoints of the whole frame (κ = {settings.landmarks.keypoint_kappa:g})", movenet, settings.landmarks.keypoint_kappa
        ),
        "movenet-boxes": sight("MoveNet, boxes alone (κ = 0)", movenet, 0.0),
        "hog": sight("HOG at close range", detector_for(settings.changed(INDOOR_HOG)), 0.0),
    }
    return [made[name] for name in names]


def run_trials(trials: int, seed: int, scene: Scene, grid: OccupancyGrid, sight: Sight) -> list[dict[str, Any]]:
    """The same people, places and views for every perception with the same seed."""
    rng = np.random.default_rng(seed)
    return [run_trial(sample_trial(grid, rng), scene, grid, sight, rng) for _ in tqdm(range(trials), desc=sight.name)]


COMPARED = (
    "face visible after, among those",
    FOUND,
    "planned within one class, of those found (after the second look, where taken)",
    "face visible after, of those found with a reachable frontal candidate",
)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m facing.bench.home", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=REPO / "docs")
    parser.add_argument(
        "--compare-seeds", default="0", help="comma-separated seeds whose trials, pooled, compare the robots (the report runs --seed)"
    )
    parser.add_argument(
        "--robots",
        default="movenet,movenet-one-look,movenet-kappa2,movenet-frame,movenet-boxes,hog",
        help="comma-separated perceptions, the first reported in full: movenet, movenet-one-look, movenet-kappa2, movenet-frame, "
        "movenet-boxes, hog",
    )
    args = parser.parse_args(argv)

    grid = home_map()
    scene = Scene()
    started = time.perf_counter()
    robots = perceptions(load_settings([]), args.robots.split(","))
    seeds = [int(seed) for seed in args.compare_seeds.split(",")]
    runs = {(p.name, seed): run_trials(args.trials, seed, scene, grid, p) for p in robots for seed in sorted({args.seed, *seeds})}
    outcomes = runs[(robots[0].name, args.seed)]
    summary = {**summarise(outcomes), **planning_speed()}
    comparison = [
        {"robot": name, "description": p.name, **{k: summarise([o for seed in seeds for o in runs[(p.name, seed)]])[k] for k in COMPARED}}
        for name, p in zip(args.robots.split(","), robots)
    ]
    print(json.dumps({"summary": summary, "comparison": comparison}, indent=1))
    command = "python -m facing.bench.home" + "".join(
        f" --{flag} {value}"
        for flag, value, default in [
            ("trials", args.trials, 200),
            ("seed", args.seed, 0),
            ("robots", args.robots, parser.get_default("robots")),
            ("compare-seeds", args.compare_seeds, parser.get_default("compare_seeds")),
        ]
        if value != default
    )
    write_report(summary, comparison, seeds, args.seed, outcomes, args.out, command, time.perf_counter() - started)


if __name__ == "__main__":
    main()
