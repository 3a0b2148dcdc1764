"""The paper's person detector: OpenCV's HOG + linear SVM (Dalal and Triggs), ``--preset paper``.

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

import threading

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from facing.core.boxes import BoxCalibration
from facing.service.perception.detectors.base import Detections, DetectorSpec, Shared, clip_to_frame, non_maximum_suppression


class HogDetector:
    """OpenCV's default HOG + linear SVM people detector on an upscaled frame, plus NMS."""

    name = "hog"
    cost_follows_area = True
    runs_on = "opencv"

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


class HogSettings(BaseModel):
    upscale: float = Field(1.5, gt=0.5, le=4.0, description="frame scale before HOG (its window holds a person 96 px tall)")
    scale_step: float = Field(
        1.2,
        gt=1.0,
        le=2.0,
        description="pyramid: scale between levels (1.1 finds a few more people, F1 0.873 against 0.864 on PETS, at 1.7× the time)",
    )
    levels: int = Field(5, ge=1, le=64, description="pyramid: levels from the upscaled frame down (5 × 1.2 from 1.5×: people 64–140 px)")
    grayscale: bool = Field(True, description="HOG on the grey image: the same F1 on PETS, about a fifth faster")
    hit_threshold: float = Field(
        -0.4, description="SVM margin a window needs to count as a person (below 0 wins back recall the coarser pyramid loses)"
    )
    # Fitted on PETS09-S2L1's train persons by `python -m facing.bench.box_calibration`: HOG's boxes
    # shrunk to tight person boxes lift its F1 at IoU 0.5 from 0.08 to 0.87 on that sequence (every 4th frame).
    box_calibration: tuple[float, float, float, float] = Field(
        (-0.0004, -0.0114, 0.5445, 0.7573), description="HOG box → person box: centre shift dx, dy and scale w, h (fractions of the box)"
    )


def build(settings: HogSettings, shared: Shared) -> HogDetector:
    return HogDetector(
        upscale=settings.upscale,
        scale_step=settings.scale_step,
        levels=settings.levels,
        hit_threshold=settings.hit_threshold,
        nms_iou=shared.nms_iou,
        calibration=BoxCalibration(*settings.box_calibration),
        grayscale=settings.grayscale,
    )


DETECTOR = DetectorSpec("hog", "the paper's: OpenCV's HOG people detector (F1 0.86 on PETS; --preset paper)", HogSettings, build)
