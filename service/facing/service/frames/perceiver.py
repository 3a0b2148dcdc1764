"""The one perception path: a frame plus what the caller knows → every person in it, typed.

REST (``/v1/frames``), the WebSocket stream, the ROS bag command and the benchmarks all call
``Perceiver.perceive``: people and their orientations (``pipeline.analyse_frame``), then each one
placed by the planner (``planning.placement``): where a camera model is known, their floor
position, and where the robot's pose is known too, the goal that sees their face and the place to
look again first. What it returns is plain data; the wire schemas (``serving``) and the bag's
messages (``robots``) only convert it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from facing.core.calibration import UNCALIBRATED, ConfidenceCalibration
from facing.core.classifier import OrientationClassifier
from facing.core.geometry import CameraModel, FloorPosition
from facing.core.view import ViewEvidence
from facing.service.config.settings import LandmarkSettings
from facing.service.perception.detectors.base import Detector
from facing.service.perception.head import OrientationHead
from facing.service.perception.landmarks import BodyLandmarker
from facing.service.perception.pipeline import KnownBoxes, LandmarkPass, Orientation, Person, analyse_crops, analyse_frame
from facing.service.perception.view import EYE_LEVEL, View
from facing.service.planning.grid import OccupancyGrid
from facing.service.planning.placement import place
from facing.service.planning.planner import Candidate, Pose2D


@dataclass(frozen=True)
class Surroundings:
    """What the caller knows beyond the pixels; each piece adds to the answer."""

    camera: CameraModel | None = None  # → floor positions
    robot: Pose2D | None = None  # the robot in the map frame; with a camera → goals and second looks
    grid: OccupancyGrid | None = None  # the map goals are planned on; None: open floor around robot and person
    view_evidence: ViewEvidence | None = None  # a stream's people of its earlier frames: what says the view with this frame's (V3)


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
    view: View = EYE_LEVEL  # how the frame's view was taken


@dataclass(frozen=True)
class Perceiver:
    """The net, a detector, the landmarks and the planner's robot radius: what perceiving a frame takes."""

    classifier: OrientationClassifier
    detector: Detector
    keypoint_kappa: float
    robot_radius_m: float
    landmarks: LandmarkPass | None = None
    calibration: ConfidenceCalibration = UNCALIBRATED  # how each answer's confidence is made
    second_look_below: float = 1.0  # a second look is proposed for answers less sure than this
    estimate_view: bool = False  # with no camera model, whether the frame's people say if it is seen from above
    view_frames: int = 1  # on a stream, the last frames whose people say it together, this one included (V3)
    stream_order: str = "turn"  # on a stream, which people a frame's share of landmarks goes to: "turn" or "due" (R2)

    @classmethod
    def configured(
        cls,
        landmarks: LandmarkSettings,
        robot_radius_m: float,
        classifier: OrientationClassifier,
        detector: Detector,
        landmarker: BodyLandmarker | None = None,
        head: OrientationHead | None = None,
        calibration: ConfidenceCalibration = UNCALIBRATED,
        second_look_below: float = 1.0,
    ) -> Perceiver:
        """The path as the landmark settings and the planner's robot radius configure it; landmarks
        where ``landmarks.people`` asks for them and a landmarker is given, with the learned head where given."""
        landmark_pass = None
        if landmarker is not None and landmarks.people > 0:
            landmark_pass = LandmarkPass(landmarker, landmarks.people, landmarks.refine, budget_ms=landmarks.frame_budget_ms, head=head)
        return cls(
            classifier,
            detector,
            landmarks.keypoint_kappa,
            robot_radius_m,
            landmark_pass,
            calibration,
            second_look_below,
            landmarks.view_from_people,
            landmarks.view_frames,
            landmarks.stream_order,
        )

    def with_detector(self, detector: Detector) -> Perceiver:
        return replace(self, detector=detector)

    def with_budget(self, budget_ms: float | None) -> Perceiver:
        """The same path with a REST request's own latency budget for the landmark pass (None: the settings')."""
        if self.landmarks is None or budget_ms is None:
            return self
        return replace(self, landmarks=replace(self.landmarks, budget_ms=budget_ms))

    def with_landmark_share(self, per_frame: int, turn: int, order: Sequence[int] | None = None) -> Perceiver:
        """The same path with a stream's share of the landmarks this frame, in turn
        (``pipeline.landmark_turn``) or, given the people's ``order`` by how due they are, the most due
        (``pipeline.landmark_due``); it replaces the REST frame budget: a stream's scheduler sets its share by its own."""
        if self.landmarks is None:
            return self
        due = None if order is None else tuple(order)
        return replace(self, landmarks=replace(self.landmarks, per_frame=per_frame, turn=turn, budget_ms=None, order=due))

    def perceive(
        self,
        image: NDArray[np.uint8],
        surroundings: Surroundings = Surroundings(),
        known: KnownBoxes | None = None,
    ) -> Perception:
        """Every person in ``image`` (RGB). With ``known`` boxes the detector is skipped and exactly
        those are classified, in order."""
        analysis = analyse_frame(
            image,
            self.classifier,
            self.detector,
            known,
            self.keypoint_kappa,
            self.landmarks,
            surroundings.camera,
            self.calibration,
            self.estimate_view,
            surroundings.view_evidence,
        )
        camera, robot, grid = surroundings.camera, surroundings.robot, surroundings.grid
        persons = []
        for person in analysis.persons:
            unsure = (person.orientation.confidence or 0.0) < self.second_look_below
            placed = place(person.box, person.orientation.continuous_deg, camera, robot, grid, self.robot_radius_m, unsure)
            persons.append(SeenPerson(person, placed.position, placed.in_map, placed.goal, placed.second_look))
        return Perception(persons, analysis.width, analysis.height, dict(analysis.timings_ms), analysis.view)

    def perceive_crops(self, crops: Sequence[NDArray[np.uint8]], started: float | None = None) -> list[Orientation]:
        """One orientation per pre-cut crop (RGB), each crop one person (``pipeline.analyse_crops``);
        the landmark budget counts from ``started`` (a ``perf_counter`` time; None: now)."""
        return analyse_crops(crops, self.classifier, self.landmarks, started, self.calibration)
