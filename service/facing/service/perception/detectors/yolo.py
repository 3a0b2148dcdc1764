"""A person detector from a YOLO model in the Ultralytics ONNX export format (users bring one).

``yolo export format=onnx`` writes one input ``images`` (N × 3 × S × S, RGB in [0, 1], the
frame letterboxed into the square with grey 114 borders) and one output in either layout:

- YOLOv8 / YOLO11: ``1 × (4 + classes) × candidates``, each column cx, cy, w, h in input pixels
  and one score per class (already sigmoid);
- end-to-end (YOLOv10, or ``nms=True``): ``1 × candidates × 6``, x1, y1, x2, y2, score, class.

The model's metadata gives its input size (``imgsz``) where the input shape is dynamic.
Candidates of the person class above the score threshold are kept, mapped back through the
letterbox, and non-maximum suppression removes duplicates.
"""

from __future__ import annotations

import ast
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from facing.core.boxes import BoxCalibration
from facing.core.onnx_sessions import OnnxOptions, open_session, runs_on
from facing.core.paths import ExistingFile
from facing.service.perception.detectors.base import Detections, DetectorSpec, clip_to_frame, network_builder, non_maximum_suppression

LETTERBOX_GREY = 114


def letterbox(image: NDArray[np.uint8], size: int) -> tuple[NDArray[np.uint8], float, tuple[float, float]]:
    """``image`` scaled to fit a ``size`` square, centred on grey; the scale and the (x, y) padding."""
    height, width = image.shape[:2]
    scale = min(size / width, size / height)
    new_w, new_h = round(width * scale), round(height * scale)
    resized = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR) if (new_w, new_h) != (width, height) else image
    pad_x, pad_y = (size - new_w) / 2, (size - new_h) / 2
    canvas = np.full((size, size, 3), LETTERBOX_GREY, dtype=np.uint8)
    top, left = round(pad_y - 0.1), round(pad_x - 0.1)
    canvas[top : top + new_h, left : left + new_w] = resized
    return canvas, scale, (float(left), float(top))


def _input_size(session: ort.InferenceSession) -> int:
    shape = session.get_inputs()[0].shape
    if isinstance(shape[2], int) and isinstance(shape[3], int):
        if shape[2] != shape[3]:
            raise ValueError(f"a YOLO model's input must be square, not {shape[2]}×{shape[3]}")
        return int(shape[2])
    meta = session.get_modelmeta().custom_metadata_map
    if "imgsz" in meta:
        size = ast.literal_eval(meta["imgsz"])
        return int(size[0] if isinstance(size, (list, tuple)) else size)
    return 640


def _person_class(session: ort.InferenceSession, default: int) -> int:
    """The index of 'person' in the model's class names (Ultralytics metadata), else ``default``."""
    names_text = session.get_modelmeta().custom_metadata_map.get("names")
    if names_text:
        try:
            names = ast.literal_eval(names_text)
        except (ValueError, SyntaxError):
            return default
        if isinstance(names, dict):
            for index, name in names.items():
                if str(name).lower() == "person":
                    return int(index)
    return default


def decode_output(
    output: NDArray[np.float32], person_class: int, score_threshold: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Boxes [x, y, w, h] in the model's input pixels and scores, for the person class."""
    rows = np.asarray(output[0], dtype=np.float64)
    if rows.ndim != 2:
        raise ValueError(f"unexpected YOLO output shape {output.shape}")
    if rows.shape[1] == 6 and rows.shape[0] != 6:  # end-to-end: x1, y1, x2, y2, score, class
        keep = (rows[:, 5].round() == person_class) & (rows[:, 4] >= score_threshold)
        x1, y1, x2, y2 = rows[keep, :4].T
        return np.stack([x1, y1, x2 - x1, y2 - y1], axis=1), rows[keep, 4]
    if rows.shape[0] < 5:
        raise ValueError(f"unexpected YOLO output shape {output.shape}: expected 1 × (4 + classes) × candidates")
    if person_class >= rows.shape[0] - 4:
        raise ValueError(f"the model has {rows.shape[0] - 4} classes; the person class {person_class} is not among them")
    scores = rows[4 + person_class]
    keep = scores >= score_threshold
    cx, cy, w, h = rows[:4, keep]
    return np.stack([cx - w / 2, cy - h / 2, w, h], axis=1), scores[keep]


class YoloDetector:
    """People from a user's Ultralytics YOLO ONNX model, on ONNX Runtime."""

    name = "yolo"
    cost_follows_area = False

    def __init__(
        self,
        path: Path,
        score_threshold: float = 0.25,
        nms_iou: float = 0.45,
        person_class: int = 0,
        calibration: BoxCalibration | None = None,
        onnx: OnnxOptions | None = None,
    ) -> None:
        self.session = open_session(path, onnx)
        self.runs_on = runs_on(self.session)
        self.input_name = self.session.get_inputs()[0].name
        outputs = self.session.get_outputs()
        if len(self.session.get_inputs()) != 1 or not outputs or len(outputs[0].shape) != 3:
            raise ValueError(f"{path} is not a YOLO model in the Ultralytics export format: one input, an output of rank 3")
        self.size = _input_size(self.session)
        self.person_class = _person_class(self.session, person_class)
        self.score_threshold = score_threshold
        self.nms_iou = nms_iou
        self.calibration = calibration or BoxCalibration()

    def detect(self, image: NDArray[np.uint8]) -> Detections:
        boxed, scale, (pad_x, pad_y) = letterbox(image, self.size)
        tensor = (boxed.astype(np.float32) / 255.0).transpose(2, 0, 1)[None]
        (output, *_) = self.session.run(None, {self.input_name: tensor})
        boxes, scores = decode_output(output, self.person_class, self.score_threshold)
        if len(boxes) == 0:
            return Detections(np.zeros((0, 4)), np.zeros(0))
        boxes = (boxes - np.array([pad_x, pad_y, 0.0, 0.0])) / scale
        keep = non_maximum_suppression(boxes, scores, self.nms_iou)
        return clip_to_frame(self.calibration.apply(boxes[keep]), scores[keep], image.shape[1], image.shape[0])


class YoloSettings(BaseModel):
    model_path: ExistingFile | None = Field(
        None, description="a YOLO model in the Ultralytics ONNX export format (yolo export format=onnx); enables detector 'yolo'"
    )
    score_threshold: float = Field(0.25, ge=0.0, le=1.0, description="lowest person score kept")


def unavailable(settings: YoloSettings) -> str | None:
    return (
        None
        if settings.model_path is not None
        else "it needs a model of your own: --detectors.yolo.model-path or FACING_DETECTORS__YOLO__MODEL_PATH"
    )


DETECTOR = DetectorSpec("yolo", "your own Ultralytics YOLO model as ONNX", YoloSettings, network_builder(YoloDetector), unavailable)
