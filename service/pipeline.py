"""The inference pipeline: frame → people → crops → orientations. One path for all callers.

Plain functions over numpy arrays; the HTTP app, the benchmarks and the evaluation all call
``analyse_frame``, so what is measured is what is served.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from model.crop import cut_crops
from model.orientation import angle_from_probabilities, class_to_angle
from service.classifier import OrientationClassifier
from service.detector import Detector


@dataclass(frozen=True)
class Orientation:
    class_index: int  # 0…7, class k centred on 45k degrees
    angle_deg: float  # the class centre
    continuous_deg: float  # circular mean of the class centres weighted by the probabilities
    probabilities: tuple[float, ...]


@dataclass(frozen=True)
class Person:
    box: tuple[float, float, float, float]  # [x, y, w, h] pixels
    score: float | None  # detector confidence; None for boxes the client gave
    orientation: Orientation


@dataclass
class FrameAnalysis:
    persons: list[Person]
    width: int
    height: int
    timings_ms: dict[str, float] = field(default_factory=dict)


def orientations_from_probabilities(probabilities: NDArray[np.floating]) -> list[Orientation]:
    classes = np.argmax(probabilities, axis=1)
    continuous = angle_from_probabilities(probabilities) if len(probabilities) else np.zeros(0)
    return [
        Orientation(int(k), float(class_to_angle(k)), round(float(c), 2), tuple(round(float(p), 6) for p in row))
        for k, c, row in zip(classes, continuous, probabilities)
    ]


def analyse_frame(
    image: NDArray[np.uint8],
    classifier: OrientationClassifier,
    detector: Detector,
    boxes: NDArray[np.float64] | None = None,
    scores: list[float | None] | None = None,
) -> FrameAnalysis:
    """Every person in ``image`` (RGB) with their orientation.

    With ``boxes`` the detector is skipped and exactly those boxes are classified, in order
    (with their ``scores``, where some came from a detector).
    """
    timings: dict[str, float] = {}
    start = time.perf_counter()
    if boxes is None:
        detections = detector.detect(image)
        boxes, scores = detections.boxes, [float(s) for s in detections.scores]
        timings["detect"] = (time.perf_counter() - start) * 1000
    else:
        scores = list(scores) if scores is not None else [None] * len(boxes)
        timings["detect"] = 0.0
    t_classify = time.perf_counter()
    crops = cut_crops(image, boxes, classifier.config)
    orientations = orientations_from_probabilities(classifier.classify(crops))
    timings["classify"] = (time.perf_counter() - t_classify) * 1000
    persons = [
        Person(tuple(round(float(v), 2) for v in box), None if s is None else round(s, 4), o)  # type: ignore[arg-type]
        for box, s, o in zip(boxes, scores, orientations)
    ]
    return FrameAnalysis(persons, int(image.shape[1]), int(image.shape[0]), timings)
