"""A second opinion: OpenCV's Haar cascade for full bodies (Viola–Jones), fast and weak."""

from __future__ import annotations

import threading

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from facing.core.boxes import BoxCalibration
from facing.service.perception.detectors.base import Detections, DetectorSpec, Shared, clip_to_frame, non_maximum_suppression


class HaarDetector:
    """OpenCV's Haar cascade for full bodies (Viola–Jones): fast and weak, a second opinion."""

    name = "haar"
    cost_follows_area = True
    runs_on = "opencv"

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


class HaarSettings(BaseModel):
    # Fitted on PETS09-S2L1's train persons (`python -m facing.bench.box_calibration --detector haar`): F1 0.26 → 0.58.
    box_calibration: tuple[float, float, float, float] = Field(
        (0.0375, 0.0211, 0.6021, 0.8579), description="Haar box → person box: centre shift dx, dy and scale w, h"
    )


def build(settings: HaarSettings, shared: Shared) -> HaarDetector:
    return HaarDetector(nms_iou=shared.nms_iou, calibration=BoxCalibration(*settings.box_calibration))


DETECTOR = DetectorSpec("haar", "OpenCV's full-body Haar cascade: faster, weaker (F1 0.58 on PETS)", HaarSettings, build)
