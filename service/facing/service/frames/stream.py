"""A stream's frames through the perception path, one after another, with no socket: the
scheduler's plan for each, the tracks over them, each frame's answer, and the stream's
configuration. The WebSocket session (``serving.stream``) and the ROS bag command
(``facing.service.robots``) both run their frames here, so a bag is read exactly as a stream of its
frames would be. Everything here is plain data; the session and the bag turn it into their own
messages.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from facing.core.errors import FacingError
from facing.core.geometry import CameraModel
from facing.core.view import ViewEvidence
from facing.service.frames.networks import Networks
from facing.service.frames.perceiver import Perceiver, SeenPerson, Surroundings
from facing.service.frames.scheduling import Detection, FramePlan, StreamScheduler
from facing.service.perception import strips
from facing.service.perception.detectors.base import Detections, Detector
from facing.service.perception.pipeline import KnownBoxes, detect_people
from facing.service.perception.view import EYE_LEVEL, View
from facing.service.planning.maps import MapStore
from facing.service.planning.planner import Pose2D
from facing.service.tracking.tracking import WALKING_WEIGHT, TrackedPerson, Tracker


@dataclass(frozen=True)
class StreamPerson:
    """One person of a stream's frame: as the frame's path saw them, and their track."""

    seen: SeenPerson
    track: TrackedPerson


@dataclass(frozen=True)
class FrameAnswer:
    """A processed frame: its plan, its people with their tracks, and what it cost."""

    plan: FramePlan
    persons: list[StreamPerson]
    image: NDArray[np.uint8]  # the frame, RGB, for views that draw on it
    timings_ms: dict[str, float]
    camera: CameraModel | None  # what the people were placed with
    robot: Pose2D | None
    view: View = EYE_LEVEL  # how the frame's view was taken

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    def nearest_with_goal(self) -> StreamPerson | None:
        """The nearest person the planner gave a goal: whose goal and second look the robot is sent to."""
        placed = [(p.seen.position.range_m, n) for n, p in enumerate(self.persons) if p.seen.goal is not None and p.seen.position]
        return self.persons[min(placed)[1]] if placed else None


@dataclass(frozen=True)
class StreamConfiguration:
    """A stream's whole configuration, as each config message is answered."""

    budget_ms: float
    detector: str
    detect_every: int | None  # None: 'auto'
    camera: CameraModel | None
    walking_fusion: bool
    robot: Pose2D | None  # for frames that bring none
    map_id: str | None  # None: open floor


class Keep:
    """A change's field left out: the setting stays as it is (None is a value: 'none', or 'auto')."""

    def __repr__(self) -> str:
        return "KEEP"


KEEP = Keep()


@dataclass(frozen=True)
class StreamChange:
    """What a config message changes: each field given, the rest ``KEEP``."""

    budget_ms: float | Keep = KEEP
    detector: str | Keep = KEEP
    detect_every: int | None | Keep = KEEP
    camera: CameraModel | None | Keep = KEEP
    walking_fusion: bool | Keep = KEEP
    robot: Pose2D | None | Keep = KEEP
    map_id: str | None | Keep = KEEP


class InvalidConfig(FacingError):
    """A change the stream cannot take (a detector it does not have, a map it does not store)."""

    code = "invalid_control"


@dataclass(frozen=True)
class DetectedFrame:
    """A stream's frame after its first stage (``StreamFrames.detect``): its plan and what its
    detection found; the second stage (``StreamFrames.finish``) does the rest."""

    image: NDArray[np.uint8]  # RGB
    when: float  # seconds, the stream's clock
    robot: Pose2D | None  # the frame's own pose, where it brought one
    camera: CameraModel | None | Keep  # the frame's own camera (a robot's, from tf at its stamp); KEEP: the stream's
    started: float  # when its handling began (a ``perf_counter`` time)
    decode_ms: float
    plan: FramePlan
    detector: Detector  # the one it was detected with (a config message may switch the stream's)
    found: Detections | None  # None: the plan detected nothing (Detection.TRACKS)
    region: strips.Strip | None  # the strip searched, for Detection.STRIP
    detect_ms: float

    def known_boxes(self, predicted: NDArray[np.float64]) -> tuple[KnownBoxes, float]:
        """The boxes the frame's people are read in, with the tracks' ``predicted`` boxes where the
        plan carries them (all of them with no detection; those outside a strip's own columns for a
        strip); and the fraction of the frame's width the detector searched."""
        if self.found is None:
            return KnownBoxes(predicted), 1.0
        scores: list[float | None] = [float(v) for v in self.found.scores]
        keypoints: list[NDArray[np.float64] | None] | None = None if self.found.keypoints is None else list(self.found.keypoints)
        if self.region is None:
            return KnownBoxes(self.found.boxes, scores, keypoints), 1.0
        carried = predicted[strips.carried_over(self.region, predicted, self.found.boxes)]
        boxes = np.concatenate([self.found.boxes, carried]) if len(carried) else self.found.boxes
        scores = [round(float(v), 4) for v in self.found.scores] + [None] * len(carried)
        keypoints = None if keypoints is None else [*keypoints, *[None] * len(carried)]
        return KnownBoxes(boxes, scores, keypoints), max(self.region.x1 - self.region.x0, 1) / self.image.shape[1]


class StreamFrames:
    """One stream's state: its detector, camera, robot pose and map, its scheduler and its tracks."""

    def __init__(self, networks: Networks, budget_ms: float, camera: CameraModel | None = None, maps: MapStore | None = None) -> None:
        self.perceiver: Perceiver = networks.perceiver
        self.detectors = networks.detectors
        self.detector = networks.detector
        self.maps = maps
        self.camera = camera
        self.robot: Pose2D | None = None  # the robot's pose in the map frame: with a camera, answers carry goals
        self.map_id: str | None = None
        landmarks = self.perceiver.landmarks
        self.scheduler = StreamScheduler(budget_ms, self.detector.cost_follows_area, landmarks.people if landmarks else 0)
        self.tracker = Tracker()
        # The scheduler's, the tracks' and the configuration's state, read and changed by both
        # stages (``detect`` of one frame may run while ``finish`` of the one before does).
        self.state = threading.RLock()
        # The people of the stream's last frames, for the view they say with each frame's own (V3).
        earlier = self.perceiver.view_frames - 1
        self.view_evidence = ViewEvidence(earlier) if self.perceiver.estimate_view and earlier > 0 else None

    def configure(self, change: StreamChange) -> StreamConfiguration:
        """The fields given, checked against what the stream can have first, then applied all
        together (a change refused with ``InvalidConfig`` changes nothing); the whole configuration after it."""
        with self.state:
            if not isinstance(change.detector, Keep) and change.detector not in self.detectors:
                raise InvalidConfig(f"detector must be one of {sorted(self.detectors)}")
            if isinstance(change.map_id, str) and (self.maps is None or change.map_id not in self.maps):
                raise InvalidConfig(f"no stored map {change.map_id!r}: store it with PUT /v1/maps/{{id}}")
            if not isinstance(change.budget_ms, Keep):
                self.scheduler.budget_ms = change.budget_ms
            if not isinstance(change.detector, Keep):
                self.detector = self.detectors[change.detector]
                self.scheduler.cost_follows_area = self.detector.cost_follows_area
            if not isinstance(change.detect_every, Keep):
                self.scheduler.detect_every = change.detect_every
            if not isinstance(change.walking_fusion, Keep):
                self.tracker.walking_weight = WALKING_WEIGHT if change.walking_fusion else 0.0
            if not isinstance(change.camera, Keep):
                self.camera = change.camera
            if not isinstance(change.robot, Keep):
                self.robot = change.robot
            if not isinstance(change.map_id, Keep):
                self.map_id = change.map_id
            return self.configuration()

    def configuration(self) -> StreamConfiguration:
        return StreamConfiguration(
            budget_ms=self.scheduler.budget_ms,
            detector=self.detector.name,
            detect_every=self.scheduler.detect_every,
            camera=self.camera,
            walking_fusion=self.tracker.walking_weight > 0,
            robot=self.robot,
            map_id=self.map_id,
        )

    def process(
        self, image: NDArray[np.uint8], when: float, robot: Pose2D | None = None, started: float | None = None, decode_ms: float = 0.0
    ) -> FrameAnswer:
        """One RGB frame, taken at ``when`` (seconds), through both stages one after the other
        (``detect`` then ``finish``, which say what the arguments are): the perception path as the
        scheduler plans it, and its tracks."""
        return self.finish(self.detect(image, when, robot, started, decode_ms))

    def detect(
        self,
        image: NDArray[np.uint8],
        when: float,
        robot: Pose2D | None = None,
        started: float | None = None,
        decode_ms: float = 0.0,
        camera: CameraModel | None | Keep = KEEP,
    ) -> DetectedFrame:
        """A frame's first stage: its plan, and the detection it plans (the whole frame, one strip,
        or none). It reads the stream's state only to plan, so it may run while the frame before
        is in ``finish`` (the two-stage pipeline: the two stages on two cores). ``robot`` and
        ``camera`` are this frame's pose and camera where it brings its own (a robot's, looked up
        at its stamp), ``started`` when its handling began (a ``perf_counter`` time) and
        ``decode_ms`` what decoding it cost."""
        started = time.perf_counter() if started is None else started
        with self.state:
            plan = self.scheduler.plan(has_tracks=bool(self.tracker.tracks))
            self.scheduler.begin(plan)
            detector = self.detector
            tracked = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0]) if plan.detection is Detection.STRIP else None
        detect_started = time.perf_counter()
        found, region = None, None
        if plan.detection is Detection.STRIP:
            region = plan.strip(image.shape[1], tracked if tracked is not None else np.zeros((0, 4)))
        if plan.detection is not Detection.TRACKS:
            found = detect_people(detector, image, region)
        detect_ms = (time.perf_counter() - detect_started) * 1000 if found is not None else 0.0
        return DetectedFrame(image, when, robot, camera, started, decode_ms, plan, detector, found, region, detect_ms)

    def finish(self, frame: DetectedFrame) -> FrameAnswer:
        """A frame's second stage, after its ``detect``: the people (with the tracks the plan
        carries), their orientations, placements and tracks. Frames finish in the order they were detected."""
        image, when, plan = frame.image, frame.when, frame.plan
        with self.state:
            self.tracker.advance_clock(when)
            forgotten = plan.detection is not Detection.FULL and not self.tracker.tracks
            predicted = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0])
            robot = frame.robot or self.robot
            camera = self.camera if isinstance(frame.camera, Keep) else frame.camera
            grid = None if self.map_id is None or self.maps is None else self.maps.get(self.map_id)
            around = Surroundings(camera, robot, grid, self.view_evidence)
        if forgotten:  # the clock jumped after the plan meant to carry tracks: none are left, so the whole frame is searched
            detect_started = time.perf_counter()
            found = detect_people(frame.detector, image)
            detect_ms = frame.detect_ms + (time.perf_counter() - detect_started) * 1000
            plan = replace(plan, detection=Detection.FULL, detect_ms=detect_ms)
            frame = replace(frame, plan=plan, found=found, region=None, detect_ms=detect_ms)
        known, searched = frame.known_boxes(predicted)
        with self.state:
            order = self.tracker.due_order(known.boxes, when) if self.perceiver.stream_order == "due" else None
        perceiver = self.perceiver.with_detector(frame.detector).with_landmark_share(plan.landmark_people, plan.turn, order)
        perception = perceiver.perceive(image, around, known)
        timings = dict(perception.timings_ms)
        timings["detect"] = frame.detect_ms
        perception.timings_ms = {"decode": frame.decode_ms, **timings, "total": (time.perf_counter() - frame.started) * 1000}
        read = sum(seen.person.orientation.landmark_confidence is not None for seen in perception.persons)
        people = [seen.person for seen in perception.persons]
        with self.state:
            self.scheduler.done(plan, perception.timings_ms, read, searched)
            tracks = self.tracker.update(
                np.array([p.box for p in people], dtype=np.float64).reshape(-1, 4),
                np.array([p.orientation.continuous_deg for p in people], dtype=np.float64),
                when,
                around.camera,
                np.array([p.track_weight for p in people], dtype=np.float64),
                np.array([np.nan if p.orientation.landmark_confidence is None else p.orientation.confidence for p in people]),
            )
        persons = [StreamPerson(seen, track) for seen, track in zip(perception.persons, tracks)]
        return FrameAnswer(plan, persons, image, perception.timings_ms, around.camera, robot, perception.view)
