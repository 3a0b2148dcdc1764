"""The one perception path: a decoded frame plus what the caller knows → every person in it, typed.

REST (``/v1/frames``), the WebSocket stream and the benchmarks all call ``Perceiver.perceive``:
people and their orientations (``pipeline.analyse_frame``), then, where a camera model is known,
each one's floor position, and where the robot's pose is known too, the goal that sees their face
and the place to look again first. The HTTP schemas only convert what this returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from facing.core.classifier import OrientationClassifier
from facing.core.geometry import CameraModel, FloorPosition, person_position
from facing.service.perception.detectors.base import Detector
from facing.service.perception.landmark_orientation import elevated_view
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, Orientation, Person, analyse_crops, analyse_frame
from facing.service.planning.grid import OccupancyGrid, open_floor
from facing.service.planning.planner import Candidate, Pose2D, person_in_map, plan
from facing.service.planning.second_look import second_viewpoint
from facing.service.serving.settings import Settings


@dataclass(frozen=True)
class Surroundings:
    """What the caller knows beyond the pixels; each piece adds to the answer."""

    camera: CameraModel | None = None  # → floor positions
    robot: Pose2D | None = None  # the robot in the map frame; with a camera → goals and second looks
    grid: OccupancyGrid | None = None  # the map goals are planned on; None: open floor around robot and person


@dataclass(frozen=True)
class SeenPerson:
    """One person as the robot sees them: the pipeline's person and what the surroundings add."""

    person: Person
    position: FloorPosition | None = None  # base frame, from the box's foot point; None without a camera or above the horizon
    in_map: Pose2D | None = None  # the person in the map frame (position and facing yaw), with the robot's pose
    goal: Candidate | None = None  # where to stand to see their face; None: no reachable candidate
    second_look: Pose2D | None = None  # where to look at them again first


@dataclass
class Perception:
    persons: list[SeenPerson]
    width: int
    height: int
    timings_ms: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Perceiver:
    """The net, a detector, the landmarks and the planner's robot radius: what perceiving a frame takes."""

    classifier: OrientationClassifier
    detector: Detector
    keypoint_kappa: float
    robot_radius_m: float
    landmarks: LandmarkPass | None = None

    @classmethod
    def configured(
        cls, settings: Settings, classifier: OrientationClassifier, detector: Detector, landmarker: BodyLandmarker | None = None
    ) -> Perceiver:
        """The path as the service's settings configure it; landmarks where ``landmark_people`` asks
        for them and a landmarker is given."""
        landmarks = None
        if landmarker is not None and settings.landmarks.people > 0:
            landmarks = LandmarkPass(
                landmarker, settings.landmarks.people, settings.landmarks.refine, budget_ms=settings.landmarks.frame_budget_ms
            )
        return cls(classifier, detector, settings.landmarks.keypoint_kappa, settings.planner.robot_radius_m, landmarks)

    def with_detector(self, detector: Detector) -> Perceiver:
        return replace(self, detector=detector)

    def with_budget(self, budget_ms: float | None) -> Perceiver:
        """The same path with a REST request's own latency budget for the landmark pass (None: the settings')."""
        if self.landmarks is None or budget_ms is None:
            return self
        return replace(self, landmarks=replace(self.landmarks, budget_ms=budget_ms))

    def with_landmark_share(self, per_frame: int, turn: int) -> Perceiver:
        """The same path with a stream's share of the landmarks this frame (``pipeline.landmark_turn``),
        which replaces the REST frame budget: a stream's scheduler sets its share by its own."""
        if self.landmarks is None:
            return self
        return replace(self, landmarks=replace(self.landmarks, per_frame=per_frame, turn=turn, budget_ms=None))

    def perceive(
        self,
        image: NDArray[np.uint8],
        surroundings: Surroundings = Surroundings(),
        known: KnownBoxes | None = None,
    ) -> Perception:
        """Every person in ``image`` (RGB). With ``known`` boxes the detector is skipped and exactly
        those are classified, in order."""
        elevated = elevated_view(surroundings.camera)
        analysis = analyse_frame(image, self.classifier, self.detector, known, self.keypoint_kappa, self.landmarks, elevated)
        persons = [self.place(person, surroundings) for person in analysis.persons]
        return Perception(persons, analysis.width, analysis.height, dict(analysis.timings_ms))

    def perceive_crops(self, crops: Sequence[NDArray[np.uint8]], started: float | None = None) -> list[Orientation]:
        """One orientation per pre-cut crop (RGB), each crop one person (``pipeline.analyse_crops``);
        the landmark budget counts from ``started`` (a ``perf_counter`` time; None: now)."""
        return analyse_crops(crops, self.classifier, self.landmarks, started)

    def place(self, person: Person, surroundings: Surroundings) -> SeenPerson:
        camera, robot = surroundings.camera, surroundings.robot
        position = person_position(camera, person.box, person.orientation.continuous_deg) if camera else None
        if position is None or robot is None:
            return SeenPerson(person, position)
        target = person_in_map(robot, position.x, position.y, position.facing_yaw)
        grid = surroundings.grid or open_floor([(target.x, target.y), (robot.x, robot.y)])
        planned = plan(target, robot, grid, self.robot_radius_m)
        # The second look only on the stored map (None: open floor), not the goal's made-up patch of floor.
        look = second_viewpoint(surroundings.grid, (target.x, target.y), robot, self.robot_radius_m)
        return SeenPerson(person, position, target, planned.goal, look)
