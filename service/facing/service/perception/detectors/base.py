"""What every person detector is: an image in, boxes [x, y, w, h] and scores out; and the
pieces they share (suppression, clipping, the frame size they see, their entry in the registry)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel

from facing.core.boxes import BoxCalibration, clip_boxes
from facing.core.onnx_sessions import OnnxOptions


@dataclass(frozen=True)
class Detections:
    boxes: NDArray[np.float64]  # N × 4, [x, y, w, h] in pixels of the input frame
    scores: NDArray[np.float64]  # N, higher is more confident; scale depends on the detector
    keypoints: NDArray[np.float64] | None = None  # N × 17 × [x, y, score] (COCO order), where the detector gives them

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


class Detector(Protocol):
    name: str
    calibration: BoxCalibration  # detector box → tight person box
    # Whether a part of the frame costs less than the whole: true for HOG's and Haar's windows
    # over the pixels, false for a network that scales any input to its own size (MoveNet, CenterNet, YOLO).
    cost_follows_area: bool
    runs_on: str  # an ONNX Runtime execution provider (cpu, cuda, tensorrt, openvino), or opencv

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

    def __init__(self, inner: Detector, max_side: int, name: str | None = None) -> None:
        self.inner = inner
        self.max_side = max_side
        self.name = name or inner.name
        self.cost_follows_area = inner.cost_follows_area
        self.runs_on = inner.runs_on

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


@dataclass(frozen=True)
class Shared:
    """What every detector is built with besides its own settings."""

    nms_iou: float  # non-maximum suppression overlap
    onnx: OnnxOptions  # how the detectors that are networks open their ONNX Runtime sessions


DetectorSettingsT = TypeVar("DetectorSettingsT", bound=BaseModel)


def always_available(_: BaseModel) -> str | None:
    return None


def network_builder(detector: Callable[..., Detector]) -> Callable[[Any, Shared], Detector]:
    """The ``build`` of a detector that is an ONNX network: ``detector(model_path, **its other
    settings, nms_iou=…, onnx=…)``, so a network's settings fields are its constructor's keywords."""

    def build(settings: Any, shared: Shared) -> Detector:
        own = settings.model_dump(exclude={"model_path"})
        return detector(settings.model_path, **own, nms_iou=shared.nms_iou, onnx=shared.onnx)

    return build


@dataclass(frozen=True)
class DetectorSpec(Generic[DetectorSettingsT]):
    """One detector's entry in the registry (``registry.py``): the settings group
    ``detectors.<name>``, the docs' table and ``build_detectors`` are made from it."""

    name: str  # what settings, requests and streams call it
    summary: str  # one line for the docs' table and the settings' help
    settings: type[DetectorSettingsT]  # its own knobs, defaults included
    build: Callable[[DetectorSettingsT, Shared], Detector]
    # Why it cannot be built from these settings (a model the user must bring), or None.
    unavailable: Callable[[DetectorSettingsT], str | None] = always_available
