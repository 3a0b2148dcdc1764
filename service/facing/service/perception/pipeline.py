"""The inference pipeline: frame → people → crops → orientations. One path for all callers.

Plain functions over numpy arrays; the HTTP app, the benchmarks and the evaluation all call
``analyse_frame``, so what is measured is what is served.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from facing.core.calibration import UNCALIBRATED, ConfidenceCalibration, confidence_score
from facing.core.classifier import OrientationClassifier
from facing.core.crop import cut_crops, cut_whole
from facing.core.geometry import CameraModel
from facing.core.orientation import angle_from_probabilities, class_to_angle, pooled_probabilities
from facing.core.view import ViewEvidence
from facing.service.perception import strips
from facing.service.perception.detectors.base import Detections, Detector
from facing.service.perception.head import OrientationHead
from facing.service.perception.keypoint_orientation import DEFAULT_KAPPA, fuse, keypoint_theta
from facing.service.perception.landmark_orientation import fuse_landmarks, net_is_weighed_in, track_weight
from facing.service.perception.landmarks import BodyLandmarker, BodyLandmarks
from facing.service.perception.view import EYE_LEVEL, View, frame_view

Source = Literal["net", "keypoints", "landmarks", "head"]


@dataclass(frozen=True)
class Orientation:
    class_: int  # the class k, centred on 45k degrees (the JSON's "class")
    class_centre_deg: float
    continuous_deg: float  # circular mean of the class centres weighted by the probabilities
    probabilities: tuple[float, ...]
    keypoint_deg: float | None = None  # θ from the keypoints alone, where they were weighed in
    landmark_deg: float | None = None  # θ from the 3D landmarks alone, where they were weighed in
    landmark_confidence: float | None = None
    sources: tuple[Source, ...] = ("net",)  # what the probabilities weigh

    @property
    def confidence(self) -> float:
        """The probability that ``class_`` is right: the probabilities are calibrated so that their
        largest is it (``core.calibration``)."""
        return max(self.probabilities)


@dataclass(frozen=True)
class Person:
    box: tuple[float, float, float, float]  # [x, y, w, h] pixels
    score: float | None  # detector confidence; None for boxes the client gave
    orientation: Orientation
    keypoints: tuple[tuple[float, float, float], ...] | None = None  # 17 × (x, y, score), COCO order; MoveNet only
    track_weight: float = 1.0  # how far this reading should move a stream's track of the person (landmark_orientation.track_weight)


@dataclass
class FrameAnalysis:
    persons: list[Person]
    width: int
    height: int
    timings_ms: dict[str, float] = field(default_factory=dict)
    view: View = EYE_LEVEL  # how the frame's view was taken (given, estimated or assumed)


@dataclass(frozen=True)
class LandmarkPass:
    """3D landmarks for the ``people`` tallest people of each frame (the nearest, for a robot);
    the rest keep the net's answer (in a stream, their tracks carry what they were last seen as)."""

    landmarker: BodyLandmarker
    people: int
    refine: bool = False  # a second pass on the region the first pass's landmarks give
    per_frame: int | None = None  # a stream's share: this many of the ``people`` a frame, in turn (None: all)
    turn: int = 0  # which of them this frame, counted in frames
    budget_ms: float | None = None  # REST: read while the frame's analysis has taken less than this (the first always)
    head: OrientationHead | None = None  # the learned head, pooled in for each person whose landmarks are read
    order: tuple[int, ...] | None = None  # a stream's people by how due their readings are (R2); None: in turn

    def chosen(self, boxes: NDArray[np.floating]) -> list[int]:
        if self.order is not None:
            return landmark_due(boxes, self.people, self.per_frame, self.order)
        return landmark_turn(boxes, self.people, self.per_frame, self.turn)

    def read(self, boxes: NDArray[np.floating], started: float, image_of: Callable[[int], NDArray[np.uint8]]) -> dict[int, BodyLandmarks]:
        """The chosen people's landmarks, tallest first, person ``i`` read in ``image_of(i)`` (a
        frame's people share it; crops are each their own); with a ``budget_ms``, the next one only
        while the request (since ``started``, a ``perf_counter`` time) has room left for it at the
        pass's own cost so far, so that a crowd costs the budget, not a pass per person."""
        read: dict[int, BodyLandmarks] = {}
        began = time.perf_counter()
        for n, i in enumerate(self.chosen(boxes)):
            if n and self.budget_ms is not None:
                now = time.perf_counter()
                if (now - started) * 1000 + (now - began) * 1000 / n > self.budget_ms:
                    break
            read[i] = self.landmarker.landmarks(image_of(i), boxes[i], self.refine)
        return read


def tallest(boxes: NDArray[np.floating], count: int) -> list[int]:
    """Indexes of the ``count`` tallest boxes, tallest first; the earlier box first among equals."""
    heights = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)[:, 3]
    return [int(i) for i in np.argsort(-heights, kind="stable")[: max(count, 0)]]


def landmark_turn(boxes: NDArray[np.floating], people: int, per_frame: int | None, turn: int) -> list[int]:
    """Which people get landmarks this frame: the ``people`` tallest, or where a stream can afford
    only ``per_frame`` of them, that many in turn, so that each of the tallest is read every
    ceil(people / per_frame) frames and their tracks carry their θ in between."""
    candidates = tallest(boxes, people)
    if per_frame is None or per_frame >= len(candidates):
        return candidates
    share = max(per_frame, 1)
    start = (turn * share) % len(candidates)
    return [candidates[(start + k) % len(candidates)] for k in range(share)]


def detect_people(detector: Detector, image: NDArray[np.uint8], region: strips.Strip | None = None) -> Detections:
    """A stream's first stage: the people ``detector`` finds in the whole frame, or in ``region``
    alone (a strip, ``strips.detect_in_strip``), before the frame is read (``analyse_frame`` with them as known boxes)."""
    return detector.detect(image) if region is None else strips.detect_in_strip(detector, image, region)


def landmark_due(boxes: NDArray[np.floating], people: int, per_frame: int | None, order: Sequence[int]) -> list[int]:
    """Which people get landmarks this frame where a stream orders them by how due they are
    (``Tracker.due_order``): of the ``people`` tallest, the ``per_frame`` first in ``order``."""
    candidates = set(tallest(boxes, people))
    due = [i for i in order if i in candidates]
    return due if per_frame is None else due[: max(per_frame, 1)]


def fused_orientation(
    net: NDArray[np.floating],
    height_px: float,
    keypoint_deg: float | None,
    keypoint_kappa: float,
    landmarks: BodyLandmarks | None,
    elevated: bool = False,
    head: tuple[NDArray[np.floating], float] | None = None,
    calibration: ConfidenceCalibration = UNCALIBRATED,
) -> Orientation:
    """One person's orientation from every source there is for them.

    The net counts unless the landmarks answer where it does not know the people: at eye level,
    or, seen from above (``elevated``), for someone taller than it knows (``landmark_orientation``);
    the keypoints' and the landmarks' likelihoods multiply in; then the learned head's probabilities,
    where there are any, are pooled in at their weight (``head``: probabilities and weight). Last,
    ``calibration`` makes the probabilities' largest the chance that the class is right
    (``confidence``); it cannot change the class."""
    sources: list[Source] = []
    seen = landmarks is not None and landmarks.theta_deg is not None
    if not seen or net_is_weighed_in(height_px, elevated):
        probabilities = np.asarray(net, dtype=np.float64)
        sources.append("net")
    else:
        probabilities = np.full(len(net), 1.0 / len(net))
    if keypoint_deg is not None and keypoint_kappa > 0:
        probabilities = fuse(probabilities, keypoint_deg, keypoint_kappa)
        sources.append("keypoints")
    if landmarks is not None and landmarks.theta_deg is not None:
        probabilities = fuse_landmarks(probabilities, landmarks.theta_deg, landmarks.confidence, height_px)
        sources.append("landmarks")
    if head is not None:
        probabilities = pooled_probabilities(probabilities, head[0], head[1])
        sources.append("head")
    score = None
    if calibration.reads_score:
        theta = landmarks.theta_deg if landmarks is not None else None
        route_deg = float(angle_from_probabilities(probabilities))
        score = confidence_score(probabilities, theta, None if landmarks is None else landmarks.confidence, route_deg, height_px)
    probabilities = calibration.calibrated(probabilities, score)
    # θ from the calibrated probabilities, as a sighting's fusion reads them (planning.second_look).
    continuous_deg = float(angle_from_probabilities(probabilities))
    k = int(np.argmax(probabilities))
    return Orientation(
        class_=k,
        class_centre_deg=float(class_to_angle(k)),
        continuous_deg=round(continuous_deg, 2),
        probabilities=tuple(round(float(p), 6) for p in probabilities),
        keypoint_deg=None if keypoint_deg is None or keypoint_kappa <= 0 else round(keypoint_deg, 2),
        landmark_deg=None if landmarks is None or landmarks.theta_deg is None else round(landmarks.theta_deg, 2),
        landmark_confidence=None if landmarks is None else round(landmarks.confidence, 4),
        sources=tuple(sources),
    )


@dataclass(frozen=True)
class KnownBoxes:
    """Boxes to classify instead of detecting: a client's (no scores), or ones a detector found
    earlier (a strip's, with the tracks carried over beside them)."""

    boxes: NDArray[np.float64]  # N × 4, [x, y, w, h] pixels
    scores: Sequence[float | None] | None = None  # None: no score for any
    keypoints: Sequence[NDArray[np.float64] | None] | None = None  # 17 × (x, y, score) where a detector gave them


def analyse_frame(
    image: NDArray[np.uint8],
    classifier: OrientationClassifier,
    detector: Detector,
    known: KnownBoxes | None = None,
    keypoint_kappa: float = DEFAULT_KAPPA,
    landmarks: LandmarkPass | None = None,
    camera: CameraModel | None = None,
    calibration: ConfidenceCalibration = UNCALIBRATED,
    estimate_view: bool = False,
    earlier_view: ViewEvidence | None = None,
) -> FrameAnalysis:
    """Every person in ``image`` (RGB) with their orientation.

    With ``known`` boxes the detector is skipped and exactly those are classified, in order.
    Where there are keypoints, their θ is weighed into the net's probabilities with concentration
    ``keypoint_kappa`` (0: not); with a ``landmarks`` pass, the tallest people's 3D landmarks too.
    ``camera``: the camera model where one is known, which says whether the camera sees people
    from above (``landmark_orientation.elevated_view``); without one, a robot's eye level.
    ``calibration``: how each answer's confidence is made (``fused_orientation``). With
    ``estimate_view`` and no camera model, the frame's people say whether it is seen from above
    (``perception.view``), with a stream's people of ``earlier_view`` frames beside them; the people
    a detector found in this frame (those with a score) then join ``earlier_view``, for the frames
    after it (the tracker's predicted boxes and a client's only repeat or stand in for them).
    """
    timings: dict[str, float] = {}
    start = time.perf_counter()
    if known is None:
        detections = detector.detect(image)
        found = None if detections.keypoints is None else list(detections.keypoints)
        known = KnownBoxes(detections.boxes, [float(s) for s in detections.scores], found)
        timings["detect"] = (time.perf_counter() - start) * 1000
    else:
        timings["detect"] = 0.0
    boxes = known.boxes
    size = (int(image.shape[1]), int(image.shape[0]))
    view = frame_view(camera, boxes, estimate_view, earlier_view, size)
    elevated = view.elevated
    scores = list(known.scores) if known.scores is not None else [None] * len(boxes)
    if earlier_view is not None:
        earlier_view.add(np.asarray(boxes, dtype=np.float64).reshape(-1, 4)[[s is not None for s in scores]], size)
    per_person = [None] * len(boxes) if known.keypoints is None else list(known.keypoints)
    t_classify = time.perf_counter()
    net = classifier.classify(cut_crops(image, boxes, classifier.config))
    timings["classify"] = (time.perf_counter() - t_classify) * 1000
    read: dict[int, BodyLandmarks] = {}
    if landmarks is not None:
        t_landmarks = time.perf_counter()
        read = landmarks.read(boxes, start, lambda _: image)
        timings["landmarks"] = (time.perf_counter() - t_landmarks) * 1000
    # The head learned eye-level people only: from above it is neither trained nor chosen.
    heads = {} if elevated else head_answers(landmarks, {i: image for i in read}, boxes, net, read, timings)
    keypoint_degs = [None if k is None or keypoint_kappa <= 0 else keypoint_theta(k) for k in per_person]
    orientations = [
        fused_orientation(net[i], float(boxes[i][3]), keypoint_degs[i], keypoint_kappa, read.get(i), elevated, heads.get(i), calibration)
        for i in range(len(boxes))
    ]
    rounded_keypoints = [None if person is None else tuple(tuple(round(float(v), 3) for v in k) for k in person) for person in per_person]
    landmarks_on = landmarks is not None
    persons = [
        Person(
            tuple(round(float(v), 2) for v in box),  # type: ignore[arg-type]
            None if s is None else round(s, 4),
            o,
            k,  # type: ignore[arg-type]
            track_weight(o.sources, round(float(box[3]), 2), landmarks_on, elevated),
        )
        for box, s, o, k in zip(boxes, scores, orientations, rounded_keypoints)
    ]
    return FrameAnalysis(persons, int(image.shape[1]), int(image.shape[0]), timings, view)


def analyse_crops(
    crops: Sequence[NDArray[np.uint8]],
    classifier: OrientationClassifier,
    landmarks: LandmarkPass | None = None,
    started: float | None = None,
    calibration: ConfidenceCalibration = UNCALIBRATED,
) -> list[Orientation]:
    """Each pre-cut crop (RGB) is one person, the whole crop their box: one orientation each, in
    order; with a ``landmarks`` pass the tallest crops get 3D landmarks, as the tallest of a frame do,
    within its budget counted from ``started`` (a ``perf_counter`` time; None: now)."""
    started = time.perf_counter() if started is None else started
    if not crops:
        return []
    net = classifier.classify(np.stack([cut_whole(crop, classifier.config) for crop in crops]))
    whole = np.array([[0.0, 0.0, crop.shape[1], crop.shape[0]] for crop in crops], dtype=np.float64)
    read = {} if landmarks is None else landmarks.read(whole, started, lambda i: crops[i])
    heads = head_answers(landmarks, {i: crops[i] for i in read}, whole, net, read)
    return [
        fused_orientation(p, float(whole[i][3]), None, 0.0, read.get(i), head=heads.get(i), calibration=calibration)
        for i, p in enumerate(net)
    ]


def head_answers(
    landmarks: LandmarkPass | None,
    image_of: dict[int, NDArray[np.uint8]],
    boxes: NDArray[np.floating],
    net: NDArray[np.floating],
    read: dict[int, BodyLandmarks],
    timings: dict[str, float] | None = None,
) -> dict[int, tuple[NDArray[np.float64], float]]:
    """The learned head's probabilities and weight for each person whose landmarks were read,
    where the pass has a head; the milliseconds it took in ``timings["head"]``."""
    if landmarks is None or landmarks.head is None or not read:
        return {}
    started = time.perf_counter()
    answers = landmarks.head.probabilities(image_of, boxes, net, read)
    if timings is not None:
        timings["head"] = (time.perf_counter() - started) * 1000
    weight = landmarks.head.card.weight
    return {i: (p, weight) for i, p in answers.items()}
