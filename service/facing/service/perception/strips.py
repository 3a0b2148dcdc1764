"""Detection in vertical strips, for streams that cannot afford a whole frame every time.

A stream whose full-frame detection costs more than half its latency budget detects in one of
n overlapping vertical strips per frame, in turn (how many, and when, is the stream's scheduler's:
``facing.service.frames.scheduling``), so every part of the view is searched every n
frames and no frame pays for the whole. Tracks outside the searched strip are carried over on
their predicted boxes. Strips overlap by more than the widest tracked person, so someone
standing on a seam is whole in one of the two strips; boxes cut by a strip's inner edge are
dropped (the neighbouring strip sees them whole).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from facing.core.boxes import iou_matrix
from facing.service.perception.detectors.base import Detections, Detector


@dataclass(frozen=True)
class Strip:
    index: int
    count: int
    x0: int  # searched columns [x0, x1)
    x1: int
    own0: float  # columns this strip answers for [own0, own1): tracks outside are carried over
    own1: float

    @property
    def label(self) -> str:
        return f"strip {self.index + 1}/{self.count}"


def strip(width: int, index: int, count: int, overlap: float) -> Strip:
    own0, own1 = width * index / count, width * (index + 1) / count
    x0 = max(0, math.floor(own0 - overlap))
    x1 = min(width, math.ceil(own1 + overlap))
    return Strip(index, count, x0, x1, own0, own1)


def overlap_for(width: int, boxes: NDArray[np.float64]) -> float:
    """More than the widest tracked person, and at least 8 % of the frame."""
    widest = float(boxes[:, 2].max()) if len(boxes) else 0.0
    return max(0.08 * width, 1.2 * widest)


def detect_in_strip(detector: Detector, image: NDArray[np.uint8], region: Strip) -> Detections:
    """Detections in the strip, in frame pixels, without the boxes its inner edges cut."""
    found = detector.detect(np.ascontiguousarray(image[:, region.x0 : region.x1]))
    boxes = found.boxes + np.array([region.x0, 0.0, 0.0, 0.0])
    margin = 2.0
    cut_left = region.x0 > 0
    cut_right = region.x1 < image.shape[1]
    keep = np.ones(len(boxes), dtype=bool)
    if cut_left:
        keep &= boxes[:, 0] > region.x0 + margin
    if cut_right:
        keep &= boxes[:, 0] + boxes[:, 2] < region.x1 - margin
    keypoints = None if found.keypoints is None else found.keypoints[keep] + np.array([region.x0, 0.0, 0.0])
    return Detections(boxes[keep], found.scores[keep], keypoints)


def carried_over(region: Strip, predicted: NDArray[np.float64], detected: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which predicted track boxes go on without a detection: those centred outside the columns
    the strip answers for, unless a detection in the overlap already covers them."""
    centres = predicted[:, 0] + predicted[:, 2] / 2
    away = (centres < region.own0) | (centres >= region.own1)
    if len(detected) and len(predicted):
        away &= iou_matrix(predicted, detected).max(axis=1) < 0.3
    return np.asarray(away, dtype=np.bool_)
