"""A person detector for the people close to a robot: MobileNetV3-CenterNet (MS COCO), bundled as ONNX.

CenterNet finds objects as the peaks of a heatmap and reads each one's box from the peak, so it
has no anchors, no window size and no cap on the number of people (the person class of COCO's 80
is read). At eye level it finds the large, close,
sitting and cut-off people that HOG's 64×128 window misses, and the crowds that MoveNet's six
slots cannot hold.

The model takes one RGB float image in [0, 255] whose sides are multiples of 32; the frame is
scaled so its long side is 512 and padded at the right and bottom with black, which keeps people's
shape (squeezing a wide frame into a square found 12 fewer of the eye-level dev set's 179 people
at score 0.25) and costs a 4:3 frame three quarters of the square. Its outputs, at a quarter of
the input's side, are a heatmap per COCO class and, for each cell, the distances from it to the
box's left, top, right and bottom in input pixels. A person is a cell of the person heatmap that
is the largest of its 3 × 3 neighbours, its score the heatmap's value there: the decoding of the
TensorFlow.js graph, to the bit on PETS frames, without its cap of 100 objects of every class.

Small, low-scored detections are where its false positives live: on PETS09-S2L1, traffic cones,
a rock and bins 12–31 px tall. A person shorter than ``min_height`` pixels is not reported; the
threshold and the height were fitted on PETS's train persons (``python -m facing.bench.centernet_fit``).
``scripts/convert_centernet`` makes the bundled file and ``service/facing/service/models/CENTERNET.md`` says where
it came from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field
from scipy.ndimage import maximum_filter

from facing.core.boxes import BoxCalibration
from facing.core.onnx_sessions import OnnxOptions, open_session, runs_on
from facing.core.paths import ExistingFile
from facing.service.perception.bundled import BUNDLED_CENTERNET
from facing.service.perception.detectors.base import (
    Detections,
    DetectorSpec,
    clip_to_frame,
    network_builder,
    non_maximum_suppression,
    scaled_and_padded,
)

INPUT_SIDE = 512  # the long side at the input, as the network was trained
STRIDE = 4  # input pixels per heatmap cell
PERSON_CLASS = 0  # COCO's first class
HEATMAP_OUTPUT, SIDES_OUTPUT = "tower_0/keypoints", "tower_0/wh"
# Fitted on PETS09-S2L1's train persons (`python -m facing.bench.centernet_fit`); see the module's text.
FITTED_SCORE_THRESHOLD = 0.25
FITTED_MIN_HEIGHT = 40.0


def padded_input(image: NDArray[np.uint8], long_side: int = INPUT_SIDE) -> tuple[NDArray[np.float32], float]:
    """``image`` scaled so its long side is ``long_side`` (512, as trained), padded right and bottom
    to multiples of 32; the scale."""
    return scaled_and_padded(image, long_side, np.float32)


def person_boxes(
    heatmap: NDArray[np.float32], sides: NDArray[np.float32], scale: float, score_threshold: float, min_height: float, nms_iou: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Person boxes [x, y, w, h] in frame pixels and their scores, best first, from the person
    heatmap (H × W) and the box sides (H × W × 4: left, top, right, bottom in input pixels)."""
    peaks = (heatmap == maximum_filter(heatmap, size=3, mode="constant", cval=-np.inf)) & (heatmap >= score_threshold)
    rows, cols = np.nonzero(peaks)
    scores = heatmap[rows, cols].astype(np.float64)
    left, top, right, bottom = sides[rows, cols].astype(np.float64).T
    x0, y0 = (STRIDE * cols - left) / scale, (STRIDE * rows - top) / scale
    boxes = np.stack([x0, y0, (STRIDE * cols + right) / scale - x0, (STRIDE * rows + bottom) / scale - y0], axis=1).reshape(-1, 4)
    tall_enough = boxes[:, 3] >= min_height
    boxes, scores = boxes[tall_enough], scores[tall_enough]
    # A peak is one per person already; suppression removes the odd twin peak a cell apart.
    keep = non_maximum_suppression(boxes, scores, nms_iou)
    return boxes[keep], scores[keep]


class CenterNetDetector:
    """People from the bundled MobileNetV3-CenterNet model, on ONNX Runtime."""

    name = "centernet"
    cost_follows_area = False

    def __init__(
        self,
        path: Path,
        score_threshold: float = FITTED_SCORE_THRESHOLD,
        min_height: float = FITTED_MIN_HEIGHT,
        nms_iou: float = 0.4,
        calibration: BoxCalibration | None = None,
        onnx: OnnxOptions | None = None,
    ) -> None:
        self.session = open_session(path, onnx)
        self.runs_on = runs_on(self.session)
        inputs, outputs = self.session.get_inputs(), {output.name: output.shape for output in self.session.get_outputs()}
        if (
            len(inputs) != 1
            or inputs[0].shape[-1] != 3
            or outputs.get(HEATMAP_OUTPUT, [0])[-1] != 80
            or outputs.get(SIDES_OUTPUT, [0])[-1] != 4
        ):
            raise ValueError(
                f"{path} is not the MobileNetV3-CenterNet model: one RGB image in, {HEATMAP_OUTPUT} (80 classes) and {SIDES_OUTPUT} (4) out"
            )
        self.input_name = inputs[0].name
        self.score_threshold = score_threshold
        self.min_height = min_height
        self.nms_iou = nms_iou
        self.calibration = calibration or BoxCalibration()

    def raw_output(self, image: NDArray[np.uint8], long_side: int = INPUT_SIDE) -> tuple[NDArray[np.float32], NDArray[np.float32], float]:
        """The person heatmap and the box sides for ``image`` at ``long_side``, and the scale from frame to input pixels."""
        tensor, scale = padded_input(image, long_side)
        heatmaps, sides = self.session.run([HEATMAP_OUTPUT, SIDES_OUTPUT], {self.input_name: tensor})
        return np.asarray(heatmaps[0, :, :, PERSON_CLASS], dtype=np.float32), np.asarray(sides[0], dtype=np.float32), scale

    def detect(self, image: NDArray[np.uint8], long_side: int = INPUT_SIDE) -> Detections:
        """The people in ``image``, its long side scaled to ``long_side`` (smaller is cheaper, for tall people)."""
        heatmap, sides, scale = self.raw_output(image, long_side)
        boxes, scores = person_boxes(heatmap, sides, scale, self.score_threshold, self.min_height, self.nms_iou)
        if len(boxes) == 0:
            return Detections(np.zeros((0, 4)), np.zeros(0))
        return clip_to_frame(self.calibration.apply(boxes), scores, image.shape[1], image.shape[0])


class CenterNetSettings(BaseModel):
    model_path: ExistingFile = Field(
        BUNDLED_CENTERNET, description="MobileNetV3-CenterNet (COCO people) as ONNX (scripts/convert_centernet makes it)"
    )
    # Both fitted on PETS09-S2L1's train persons by `python -m facing.bench.centernet_fit`.
    score_threshold: float = Field(FITTED_SCORE_THRESHOLD, ge=0.0, le=1.0, description="lowest person score kept")
    min_height: float = Field(
        FITTED_MIN_HEIGHT, ge=0.0, description="shortest person reported, in pixels (its false positives are small objects)"
    )


DETECTOR = DetectorSpec(
    "centernet",
    "bundled MobileNetV3-CenterNet: people close, sitting and in crowds (F1 0.91 on PETS; the default)",
    CenterNetSettings,
    network_builder(CenterNetDetector),
)
