"""The inference pipeline: frame → people → crops → orientations. One path for all callers.

Plain functions over numpy arrays; the HTTP app, the benchmarks and the evaluation all call
``analyse_frame``, so what is measured is what is served.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from facing.core.classifier import OrientationClassifier
from facing.core.crop import cut_crops
from facing.core.orientation import angle_from_probabilities, class_to_angle
from facing.service.detector import Detector
from facing.service.keypoint_orientation import DEFAULT_KAPPA, fuse, keypoint_theta


@dataclass(frozen=True)
class Orientation:
    class_: int  # the class k, centred on 45k degrees (the JSON's "class")
    class_centre_deg: float
    continuous_deg: float  # circular mean of the class centres weighted by the probabilities
    probabilities: tuple[float, ...]
    keypoint_deg: float | None = None  # θ from the keypoints alone, where they were weighed in


@dataclass(frozen=True)
class Person:
    box: tuple[float, float, float, float]  # [x, y, w, h] pixels
    score: float | None  # detector confidence; None for boxes the client gave
    orientation: Orientation
    keypoints: tuple[tuple[float, float, float], ...] | None = None  # 17 × (x, y, score), COCO order; MoveNet only


@dataclass
class FrameAnalysis:
    persons: list[Person]
    width: int
    height: int
    timings_ms: dict[str, float] = field(default_factory=dict)


def orientations_from_probabilities(
    probabilities: NDArray[np.floating], keypoint_degs: list[float | None] | None = None
) -> list[Orientation]:
    classes = np.argmax(probabilities, axis=1)
    continuous = angle_from_probabilities(probabilities) if len(probabilities) else np.zeros(0)
    degs = keypoint_degs or [None] * len(probabilities)
    return [
        Orientation(
            int(k), float(class_to_angle(k)), round(float(c), 2), tuple(round(float(p), 6) for p in row), None if d is None else round(d, 2)
        )
        for k, c, row, d in zip(classes, continuous, probabilities, degs)
    ]


def weigh_in_keypoints(
    probabilities: NDArray[np.floating], keypoints: Sequence[NDArray[np.float64] | None], kappa: float
) -> tuple[NDArray[np.floating], list[float | None]]:
    """The net's probabilities fused with each person's keypoint θ, where there is one."""
    if kappa <= 0:
        return probabilities, [None] * len(probabilities)
    degs = [None if k is None else keypoint_theta(k) for k in keypoints]
    fused = np.array([p if d is None else fuse(p, d, kappa) for p, d in zip(probabilities, degs)]).reshape(probabilities.shape)
    return fused, degs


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
) -> FrameAnalysis:
    """Every person in ``image`` (RGB) with their orientation.

    With ``known`` boxes the detector is skipped and exactly those are classified, in order.
    Where there are keypoints, their θ is weighed into the net's probabilities with concentration
    ``keypoint_kappa`` (0: not).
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
    scores = list(known.scores) if known.scores is not None else [None] * len(boxes)
    per_person = [None] * len(boxes) if known.keypoints is None else list(known.keypoints)
    t_classify = time.perf_counter()
    crops = cut_crops(image, boxes, classifier.config)
    probabilities, keypoint_degs = weigh_in_keypoints(classifier.classify(crops), per_person, keypoint_kappa)
    orientations = orientations_from_probabilities(probabilities, keypoint_degs)
    timings["classify"] = (time.perf_counter() - t_classify) * 1000
    rounded_keypoints = [None if person is None else tuple(tuple(round(float(v), 3) for v in k) for k in person) for person in per_person]
    persons = [
        Person(tuple(round(float(v), 2) for v in box), None if s is None else round(s, 4), o, k)  # type: ignore[arg-type]
        for box, s, o, k in zip(boxes, scores, orientations, rounded_keypoints)
    ]
    return FrameAnalysis(persons, int(image.shape[1]), int(image.shape[0]), timings)
