"""A person detector with keypoints: Google's MoveNet MultiPose Lightning, bundled as ONNX.

MoveNet finds up to six people in a frame and gives each a box and 17 COCO keypoints (nose,
eyes, ears, shoulders, elbows, wrists, hips, knees, ankles; left before right). It is a
single-shot network trained on people at every scale and in every pose, so it finds the large,
close, sitting and part-hidden people of an indoor robot's view that HOG's 64×128 upright-
pedestrian window does not. The keypoints come along, and their θ is weighed into the net's
(``service.keypoint_orientation``). Its boxes are tight already: fitted on PETS's train persons,
a calibration would move them by under 2 % and shrink them 9 % in width, with the same F1.

The model takes an RGB int32 image whose sides are multiples of 32; the frame is scaled so its
long side is ``size`` and padded at the right and bottom. Its output is 1 × 6 × 56: for each
person 17 × (y, x, score), then the box (ymin, xmin, ymax, xmax) and its score, all as
fractions of the padded input. ``scripts/convert_movenet`` makes the bundled file from the
TensorFlow.js release (Apache 2.0) and says where it came from.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from facing.core.boxes import BoxCalibration
from facing.core.onnx_sessions import OnnxOptions, open_session, runs_on
from facing.core.paths import ExistingFile
from facing.service.perception.bundled import BUNDLED_MOVENET
from facing.service.perception.detectors.base import (
    Detections,
    DetectorSpec,
    clip_to_frame,
    network_builder,
    non_maximum_suppression,
    scaled_and_padded,
)

KEYPOINT_NAMES = (
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
)
KEYPOINT = {name: index for index, name in enumerate(KEYPOINT_NAMES)}
CROP_CONTEXT = 1.2  # a refining crop's side, in the person's box's longer side
CROP_SIZE = 256  # the network's own size for one person filling the input; larger upscales blur it away


def padded_input(image: NDArray[np.uint8], size: int) -> tuple[NDArray[np.int32], float, tuple[int, int]]:
    """``image`` scaled so its long side is ``size``, padded right and bottom to multiples of 32;
    the scale and the padded (height, width)."""
    tensor, scale = scaled_and_padded(image, size, np.int32)
    return tensor, scale, (tensor.shape[1], tensor.shape[2])


def decode_output(
    output: NDArray[np.float32], scale: float, padded: tuple[int, int], score_threshold: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Boxes [x, y, w, h], scores and keypoints (N × 17 × [x, y, score]) in frame pixels."""
    rows = np.asarray(output, dtype=np.float64).reshape(-1, 56)
    rows = rows[rows[:, 55] >= score_threshold]
    padded_h, padded_w = padded
    keypoints = rows[:, :51].reshape(-1, 17, 3)[:, :, [1, 0, 2]]  # (y, x, score) → (x, y, score)
    keypoints[:, :, 0] *= padded_w / scale
    keypoints[:, :, 1] *= padded_h / scale
    y0, x0, y1, x1 = (rows[:, 51:55] * np.array([padded_h, padded_w, padded_h, padded_w]) / scale).T
    boxes = np.stack([x0, y0, x1 - x0, y1 - y0], axis=1)
    return boxes, rows[:, 55], keypoints


def centred_person(boxes: NDArray[np.float64], side: float) -> int:
    """Which of ``boxes`` (at least one) a square crop of ``side`` pixels is centred on."""
    centres = boxes[:, :2] + boxes[:, 2:] / 2
    return int(np.argmin(np.hypot(*(centres - side / 2).T)))


class MoveNetDetector:
    """People and their keypoints from the bundled MoveNet MultiPose model, on ONNX Runtime."""

    name = "movenet"
    cost_follows_area = False

    def __init__(
        self,
        path: Path,
        size: int = 256,
        score_threshold: float = 0.2,
        nms_iou: float = 0.4,
        calibration: BoxCalibration | None = None,
        onnx: OnnxOptions | None = None,
        refine_people: int = 0,
    ) -> None:
        if size % 32 or size < 64:
            raise ValueError(f"MoveNet's input side must be a multiple of 32 and at least 64, not {size}")
        self.session = open_session(path, onnx)
        self.runs_on = runs_on(self.session)
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1 or inputs[0].type != "tensor(int32)" or len(outputs) != 1 or outputs[0].shape[-1] != 56:
            raise ValueError(f"{path} is not a MoveNet MultiPose model: one int32 image in, 1 × 6 × 56 out")
        self.input_name = inputs[0].name
        self.size = size
        self.score_threshold = score_threshold
        self.nms_iou = nms_iou
        self.calibration = calibration or BoxCalibration()
        self.refine_people = refine_people

    def detect(self, image: NDArray[np.uint8]) -> Detections:
        tensor, scale, padded = padded_input(image, self.size)
        (output,) = self.session.run(None, {self.input_name: tensor})
        boxes, scores, keypoints = decode_output(output, scale, padded, self.score_threshold)
        if len(boxes) == 0:
            return Detections(np.zeros((0, 4)), np.zeros(0), np.zeros((0, 17, 3)))
        keep = non_maximum_suppression(boxes, scores, self.nms_iou)
        boxes, scores, keypoints = boxes[keep], scores[keep], keypoints[keep]
        for person in np.argsort(-boxes[:, 3], kind="stable")[: self.refine_people]:
            keypoints[person] = self.refined_keypoints(image, boxes[person], keypoints[person])
        return clip_to_frame(self.calibration.apply(boxes), scores, image.shape[1], image.shape[0], keypoints)

    def refined_keypoints(self, image: NDArray[np.uint8], box: NDArray[np.float64], keypoints: NDArray[np.float64]) -> NDArray[np.float64]:
        """One person's keypoints again, from MoveNet on a square crop around them alone.

        In a whole frame at 256 px a person is a fraction of the input; in their own crop they
        fill it. On simulated people with their back to the camera, MoveNet then swaps left and
        right half as often (12 % against 25 % of 788 views, seeds 11 and 12 of the simulated home)."""
        x, y, w, h = box
        zoom = CROP_SIZE / (CROP_CONTEXT * max(w, h, 1.0))
        shift_x, shift_y = CROP_SIZE / 2 - (x + w / 2) * zoom, CROP_SIZE / 2 - (y + h / 2) * zoom
        warp = np.array([[zoom, 0.0, shift_x], [0.0, zoom, shift_y]])
        crop = cv2.warpAffine(image, warp, (CROP_SIZE, CROP_SIZE), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        (output,) = self.session.run(None, {self.input_name: crop[None].astype(np.int32)})
        found, _, found_keypoints = decode_output(output, 1.0, (CROP_SIZE, CROP_SIZE), self.score_threshold)
        if len(found) == 0:  # the network does not see a person in the crop: keep what the frame gave
            return keypoints
        own = found_keypoints[centred_person(found, CROP_SIZE)]
        return np.stack([(own[:, 0] - shift_x) / zoom, (own[:, 1] - shift_y) / zoom, own[:, 2]], axis=1)


class MoveNetSettings(BaseModel):
    model_path: ExistingFile = Field(BUNDLED_MOVENET, description="MoveNet MultiPose Lightning as ONNX (scripts/convert_movenet makes it)")
    size: int = Field(
        256,
        ge=64,
        le=1024,
        multiple_of=32,
        description="the frame's long side at the network's input: 256 for people over about 100 px tall, 512 for PETS-like crowds",
    )
    score_threshold: float = Field(0.2, ge=0.0, le=1.0, description="lowest person score kept")
    refine_people: int = Field(
        0,
        ge=0,
        le=6,
        description="how many of the tallest people get their keypoints again from a crop of their own, one pass each (2 for a robot)",
    )


DETECTOR = DetectorSpec(
    "movenet", "bundled MoveNet MultiPose: people and their 17 keypoints, at most six", MoveNetSettings, network_builder(MoveNetDetector)
)
