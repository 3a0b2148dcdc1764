"""A stream's frames through the perception path, one after another, with no socket: the
scheduler's plan for each, the tracks over them, and each frame's answer. The WebSocket session
(``stream.py``) and the ROS bag command (``facing.service.robots``) both run their frames here, so a
bag is read exactly as a stream of its frames would be.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facing.core.geometry import CameraModel
from facing.service.perception import strips
from facing.service.perception.landmark_orientation import elevated_view, track_weight
from facing.service.perception.pipeline import KnownBoxes
from facing.service.serving.metrics import Metrics
from facing.service.serving.perceiver import Perception, Surroundings
from facing.service.serving.plan_schemas import RobotPoseIn
from facing.service.serving.runtime import Runtime
from facing.service.serving.scheduling import Detection, FramePlan, StreamScheduler
from facing.service.serving.schemas import ImageOut, TrackedPersonOut
from facing.service.tracking.tracking import Tracker


@dataclass(frozen=True)
class FrameAnswer:
    """A processed frame's answer but for a stream's counters, which are taken as it is sent."""

    plan: FramePlan
    persons: list[TrackedPersonOut]
    image: ImageOut
    timings_ms: dict[str, float]
    perception: Perception  # what the perception path saw, for writers that want more than the answer


class StreamFrames:
    """One stream's state: its detector, camera, robot pose and map, its scheduler and its tracks."""

    def __init__(self, runtime: Runtime, metrics: Metrics | None = None) -> None:
        self.runtime = runtime
        self.metrics = metrics
        self.camera: CameraModel | None = runtime.settings.planner.camera
        self.robot: RobotPoseIn | None = None  # the robot's pose in the map frame: with a camera, answers carry goals
        self.map_id: str | None = None
        self.detector = runtime.detector
        self.scheduler = StreamScheduler(
            budget_ms=runtime.settings.stream.budget_ms,
            cost_follows_area=self.detector.cost_follows_area,
            landmark_people=runtime.perceiver.landmarks.people if runtime.perceiver.landmarks else 0,
        )
        self.tracker = Tracker()

    def process(
        self, image: NDArray[np.uint8], when: float, robot: RobotPoseIn | None = None, started: float | None = None, decode_ms: float = 0.0
    ) -> FrameAnswer:
        """One RGB frame, taken at ``when`` (seconds), through the perception path as the scheduler
        plans it, and its tracks; ``robot`` is this frame's pose where it brings its own, ``started``
        when its handling began (a ``perf_counter`` time) and ``decode_ms`` what decoding it cost."""
        started = time.perf_counter() if started is None else started
        self.tracker.advance_clock(when)
        plan = self.scheduler.plan(has_tracks=bool(self.tracker.tracks))
        perceiver = self.runtime.perceiver.with_detector(self.detector)
        if perceiver.landmarks is not None:
            perceiver = perceiver.with_landmark_share(plan.landmark_people, plan.turn)
        robot = robot or self.robot
        surroundings = Surroundings(
            self.camera, None if robot is None else robot.pose(), None if self.map_id is None else self.runtime.maps.get(self.map_id)
        )
        searched = 1.0
        if plan.detection is Detection.FULL:
            perception = perceiver.perceive(image, surroundings)
        elif plan.detection is Detection.STRIP:
            known, detect_ms, searched = self.detect_in_strip(image, when, plan)
            perception = perceiver.perceive(image, surroundings, known)
            perception.timings_ms["detect"] = detect_ms
        else:
            carried = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0])
            perception = perceiver.perceive(image, surroundings, KnownBoxes(carried))
        perception.timings_ms = {"decode": decode_ms, **perception.timings_ms, "total": (time.perf_counter() - started) * 1000}
        read = sum(seen.person.orientation.landmark_confidence is not None for seen in perception.persons)
        self.scheduler.done(plan, perception.timings_ms, read, searched)
        if self.metrics is not None:
            self.metrics.observe_timings(perception.timings_ms)
            self.metrics.persons.inc(len(perception.persons))
        boxes = np.array([seen.person.box for seen in perception.persons], dtype=np.float64).reshape(-1, 4)
        angles = np.array([seen.person.orientation.continuous_deg for seen in perception.persons], dtype=np.float64)
        landmarks_on, elevated = perceiver.landmarks is not None, elevated_view(surroundings.camera)
        weights = np.array(
            [track_weight(seen.person.orientation.sources, seen.person.box[3], landmarks_on, elevated) for seen in perception.persons],
            dtype=np.float64,
        )
        tracks = self.tracker.update(boxes, angles, when, self.camera, weights)
        return FrameAnswer(
            plan,
            [TrackedPersonOut.from_track(seen, tracked) for seen, tracked in zip(perception.persons, tracks)],
            ImageOut(width=perception.width, height=perception.height),
            perception.timings_ms,
            perception,
        )

    def detect_in_strip(self, image: NDArray[np.uint8], when: float, plan: FramePlan) -> tuple[KnownBoxes, float, float]:
        """Detect in the planned strip; carry the tracks elsewhere over on their predicted boxes. The
        boxes to classify, what detecting cost (ms), and the fraction of the frame's width searched."""
        started = time.perf_counter()
        predicted = self.tracker.predicted_boxes(when, image.shape[1], image.shape[0])
        region = plan.strip(image.shape[1], predicted)
        found = strips.detect_in_strip(self.detector, image, region)
        detect_ms = (time.perf_counter() - started) * 1000
        carried = predicted[strips.carried_over(region, predicted, found.boxes)]
        boxes = np.concatenate([found.boxes, carried]) if len(carried) else found.boxes
        scores: list[float | None] = [round(float(v), 4) for v in found.scores] + [None] * len(carried)
        keypoints = None if found.keypoints is None else [*found.keypoints, *[None] * len(carried)]
        return KnownBoxes(boxes, scores, keypoints), detect_ms, max(region.x1 - region.x0, 1) / image.shape[1]
