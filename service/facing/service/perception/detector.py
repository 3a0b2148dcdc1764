"""Person detectors: an image in, boxes [x, y, w, h] and scores out.

OpenCV's HOG people detector has a 64×128 window that holds a person about 96 px tall, so
smaller people are invisible to it; PETS-like views hold people of 60–125 px. The frame is
therefore upscaled before detection and the boxes scaled back, and the pyramid stops after a
few levels: five scales from 1.5× down to 0.72× (step 1.2) cover people from about 64 to 140 px
tall. Against steps of 1.1 the coarser pyramid misses people between two scales; a negative
SVM threshold wins most of them back. On all 795 PETS frames (all persons, IoU 0.5, the benchmark
runs in docs/benchmarks.md): F1 0.8645 at 57 ms a frame against 0.873 at 96 ms. The settings were
chosen on the train persons alone (every 4th frame: 0.823 against 0.839).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any, Literal, Protocol, get_args

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.core.boxes import BoxCalibration, clip_boxes


@dataclass(frozen=True)
class Detections:
    boxes: NDArray[np.float64]  # N × 4, [x, y, w, h] in pixels of the input frame
    scores: NDArray[np.float64]  # N, higher is more confident; scale depends on the detector
    keypoints: NDArray[np.float64] | None = None  # N × 17 × [x, y, score] (COCO order), where the detector gives them

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


# Every detector the service can offer, by the name settings, requests and streams use.
DetectorName = Literal["hog", "haar", "movenet", "centernet", "yolo"]
DETECTOR_NAMES: tuple[DetectorName, ...] = get_args(DetectorName)


class Detector(Protocol):
    name: str
    calibration: BoxCalibration  # detector box → tight person box
    # Whether a part of the frame costs less than the whole: true for HOG's and Haar's windows
    # over the pixels, false for a network that scales any input to its own size (MoveNet, CenterNet, YOLO).
    cost_follows_area: bool

    def detect(self, image: NDArray[np.uint8]) -> Detections: ...


def non_maximum_suppression(boxes: NDArray[np.float64], scores: NDArray[np.float64], iou: float) -> NDArray[np.int64]:
    """Indices of the boxes kept, best first."""
    if len(boxes) == 0:
        return np.zeros(0, dtype=np.int64)
    # NMSBoxes insists on a non-negative score threshold; shifting the scores keeps their order.
    shifted = scores - min(0.0, float(scores.min()))
    kept = cv2.dnn.NMSBoxes(boxes.tolist(), shifted.tolist(), score_threshold=0.0, nms_threshold=iou)
    return np.asarray(kept, dtype=np.int64).reshape(-1)


def scaled_and_padded(image: NDArray[np.uint8], long_side: int, dtype: type[np.generic]) -> tuple[NDArray[Any], float]:
    """``image`` scaled so its long side is ``long_side``, padded right and bottom with black to
    multiples of 32, as a batch of one (1 × H × W × 3) of ``dtype``; and the scale. The networks that
    scale any frame to their own size (MoveNet, CenterNet) take it so: people keep their shape, and
    boxes come back to the frame by the scale alone."""
    height, width = image.shape[:2]
    scale = long_side / max(height, width)
    new_w, new_h = max(1, round(width * scale)), max(1, round(height * scale))
    resized = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    canvas = np.zeros((1, 32 * math.ceil(new_h / 32), 32 * math.ceil(new_w / 32), 3), dtype=dtype)
    canvas[0, :new_h, :new_w] = resized
    return canvas, scale


def clip_to_frame(
    boxes: NDArray[np.float64],
    scores: NDArray[np.float64],
    width: int,
    height: int,
    keypoints: NDArray[np.float64] | None = None,
) -> Detections:
    """Boxes cut to the frame; those left without a pixel are dropped (with their keypoints)."""
    clipped, _ = clip_boxes(boxes, width, height)
    visible = (clipped[:, 2] >= 1) & (clipped[:, 3] >= 1)
    return Detections(clipped[visible], scores[visible], None if keypoints is None else keypoints[visible])


class WithinSide:
    """A detector that sees frames no longer than ``max_side`` pixels: bigger ones are shrunk for it
    and its boxes and keypoints scaled back. HOG's pyramid and the Haar cascade work on copies of the
    frame at up to 1.5 times its size, so a 4096 × 4096 frame took the server from 0.2 to 1 GB and
    3 s; shrunk to 1280 px it costs what an HD frame does. Frames up to the limit are untouched."""

    def __init__(self, inner: Detector, max_side: int) -> None:
        self.inner = inner
        self.max_side = max_side
        self.name = inner.name
        self.cost_follows_area = inner.cost_follows_area

    @property
    def calibration(self) -> BoxCalibration:
        return self.inner.calibration

    @calibration.setter
    def calibration(self, calibration: BoxCalibration) -> None:
        self.inner.calibration = calibration

    def detect(self, image: NDArray[np.uint8]) -> Detections:
        height, width = image.shape[:2]
        if max(height, width) <= self.max_side:
            return self.inner.detect(image)
        scale = self.max_side / max(height, width)
        size = (max(1, round(width * scale)), max(1, round(height * scale)))
        found = self.inner.detect(np.ascontiguousarray(cv2.resize(image, size, interpolation=cv2.INTER_AREA)))
        sx, sy = width / size[0], height / size[1]
        boxes = found.boxes * np.array([sx, sy, sx, sy])
        keypoints = None if found.keypoints is None else found.keypoints * np.array([sx, sy, 1.0])
        return clip_to_frame(boxes, found.scores, width, height, keypoints)


class HogDetector:
    """OpenCV's default HOG + linear SVM people detector on an upscaled frame, plus NMS."""

    name = "hog"
    cost_follows_area = True

    def __init__(
        self,
        upscale: float = 1.5,
        scale_step: float = 1.2,
        levels: int = 5,
        hit_threshold: float = -0.4,
        nms_iou: float = 0.4,
        calibration: BoxCalibration | None = None,
        grayscale: bool = True,
    ) -> None:
        self.upscale = upscale
        self.scale_step = scale_step
        self.levels = levels
        # On grey, HOG takes one gradient instead of three and their maximum: measured on the PETS
        # train persons, the same F1 (0.839 against 0.842) at about four fifths of the time.
        self.grayscale = grayscale
        self.calibration = calibration or BoxCalibration()
        self.hit_threshold = hit_threshold
        self.nms_iou = nms_iou
        # A HOGDescriptor holds scratch buffers; one per worker thread keeps calls independent.
        self._local = threading.local()

    def _hog(self) -> cv2.HOGDescriptor:
        hog = getattr(self._local, "hog", None)
        if hog is None:
            # The defaults of cv2.HOGDescriptor() but for the number of pyramid levels.
            hog = cv2.HOGDescriptor((64, 128), (16, 16), (8, 8), (8, 8), 9, 1, -1.0, 0, 0.2, True, self.levels)
            hog.setSVMDetector(np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), dtype=np.float32))
            self._local.hog = hog
        return hog

    def detect(self, image: NDArray[np.uint8]) -> Detections:
        height, width = image.shape[:2]
        source = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if self.grayscale and image.ndim == 3 else image
        scaled = (
            cv2.resize(source, None, fx=self.upscale, fy=self.upscale, interpolation=cv2.INTER_LINEAR) if self.upscale != 1.0 else source
        )
        if scaled.shape[0] < 128 or scaled.shape[1] < 64:
            return Detections(np.zeros((0, 4)), np.zeros(0))
        rects, weights = self._hog().detectMultiScale(
            scaled, hitThreshold=self.hit_threshold, winStride=(8, 8), padding=(8, 8), scale=self.scale_step
        )
        if len(rects) == 0:
            return Detections(np.zeros((0, 4)), np.zeros(0))
        boxes = np.asarray(rects, dtype=np.float64).reshape(-1, 4) / self.upscale
        scores = np.asarray(weights, dtype=np.float64).reshape(-1)
        keep = non_maximum_suppression(boxes, scores, self.nms_iou)
        # HOG's padding lets windows hang over the edge of the frame.
        return clip_to_frame(self.calibration.apply(boxes[keep]), scores[keep], width, height)


class HaarDetector:
    """OpenCV's Haar cascade for full bodies (Viola–Jones): fast and weak, a second opinion."""

    name = "haar"
    cost_follows_area = True

    def __init__(
        self, upscale: float = 1.0, min_neighbours: int = 2, nms_iou: float = 0.4, calibration: BoxCalibration | None = None
    ) -> None:
        self.upscale = upscale
        self.min_neighbours = min_neighbours
        self.nms_iou = nms_iou
        self.calibration = calibration or BoxCalibration()
        self._local = threading.local()
        path = cv2.data.haarcascades + "haarcascade_fullbody.xml"  # type: ignore[attr-defined]
        if cv2.CascadeClassifier(path).empty():
            raise FileNotFoundError(f"OpenCV's full-body cascade is missing at {path}")
        self._path = path

    def _cascade(self) -> cv2.CascadeClassifier:
        cascade = getattr(self._local, "cascade", None)
        if cascade is None:
            cascade = self._local.cascade = cv2.CascadeClassifier(self._path)
        return cascade

    def detect(self, image: NDArray[np.uint8]) -> Detections:
        grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        if self.upscale != 1.0:
            grey = cv2.resize(grey, None, fx=self.upscale, fy=self.upscale, interpolation=cv2.INTER_LINEAR)
        rects, _, weights = self._cascade().detectMultiScale3(
            grey, scaleFactor=1.05, minNeighbors=self.min_neighbours, minSize=(28, 56), outputRejectLevels=True
        )
        if len(rects) == 0:
            return Detections(np.zeros((0, 4)), np.zeros(0))
        boxes = np.asarray(rects, dtype=np.float64).reshape(-1, 4) / self.upscale
        scores = np.asarray(weights, dtype=np.float64).reshape(-1)
        keep = non_maximum_suppression(boxes, scores, self.nms_iou)
        return clip_to_frame(self.calibration.apply(boxes[keep]), scores[keep], image.shape[1], image.shape[0])
