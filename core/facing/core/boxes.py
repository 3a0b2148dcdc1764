"""Person boxes [x, y, w, h]: their geometry (overlap, matching, calibration, clipping) and the client-given
ones parsed, checked and refused with a reason."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from facing.core.errors import InvalidBoxes

# A box side may be at most this many times the image's longer side: a person close to the camera
# is cut by the frame's edges, but no person in the frame is four frames tall. Larger boxes are a
# client's mistake and are refused, so that what is answered is a crop of someone in the image.
MAX_BOX_SCALE = 4


def parse_boxes(text: str, width: int, height: int, max_boxes: int) -> NDArray[np.float64]:
    """A JSON list of ``[x, y, w, h]`` pixel boxes → N × 4 array.

    A box may reach past the frame's edge (the crop repeats edge pixels there, as detectors'
    boxes often do) but must overlap the image, be at least a pixel a side, and at most
    ``MAX_BOX_SCALE`` times the image's longer side.
    """
    largest = MAX_BOX_SCALE * max(width, height)
    try:
        raw = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise InvalidBoxes(f"boxes must be a JSON list of [x, y, w, h] lists: {exc}") from exc
    if not isinstance(raw, list):
        raise InvalidBoxes(f"boxes must be a JSON list of [x, y, w, h] lists, got {type(raw).__name__}")
    if len(raw) > max_boxes:
        raise InvalidBoxes(f"{len(raw)} boxes given; at most {max_boxes} per request")
    boxes = np.zeros((len(raw), 4), dtype=np.float64)
    for i, box in enumerate(raw):
        if not isinstance(box, list) or len(box) != 4:
            raise InvalidBoxes(f"box {i} must be a list of four numbers [x, y, w, h], got {json.dumps(box)[:80]}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in box):
            raise InvalidBoxes(f"box {i} must hold four finite numbers, got {json.dumps(box)[:80]}")
        x, y, w, h = (float(v) for v in box)
        if w < 1 or h < 1:
            raise InvalidBoxes(f"box {i} {box} must be at least 1 pixel wide and tall")
        if w > largest or h > largest:
            raise InvalidBoxes(
                f"box {i} {box} is {w:g}×{h:g} px; a side may be at most {MAX_BOX_SCALE}× the image's longer side ({largest} px)"
            )
        if x >= width or y >= height or x + w <= 0 or y + h <= 0:
            raise InvalidBoxes(f"box {i} {box} lies outside the {width}×{height} image")
        boxes[i] = (x, y, w, h)
    return boxes


def clip_boxes(boxes: NDArray[np.float64], width: int, height: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """N boxes cut to the ``width`` × ``height`` frame, and the share of each box's area left inside."""
    x0 = np.clip(boxes[:, 0], 0, width)
    y0 = np.clip(boxes[:, 1], 0, height)
    x1 = np.maximum(np.clip(boxes[:, 0] + boxes[:, 2], 0, width), x0)  # a box of negative size keeps none
    y1 = np.maximum(np.clip(boxes[:, 1] + boxes[:, 3], 0, height), y0)
    clipped = np.stack([x0, y0, x1 - x0, y1 - y0], axis=1).reshape(-1, 4)
    area = np.maximum(boxes[:, 2], 0) * np.maximum(boxes[:, 3], 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(area > 0, clipped[:, 2] * clipped[:, 3] / area, 0.0)
    return clipped, np.nan_to_num(share, nan=0.0, posinf=0.0)


@dataclass(frozen=True)
class BoxCalibration:
    dx: float = 0.0  # centre shift, fraction of the detected width
    dy: float = 0.0  # centre shift, fraction of the detected height
    sw: float = 1.0  # width scale
    sh: float = 1.0  # height scale

    def apply(self, boxes: NDArray[np.float64]) -> NDArray[np.float64]:
        x, y, w, h = boxes.T
        cx, cy = x + w * (0.5 + self.dx), y + h * (0.5 + self.dy)
        w2, h2 = w * self.sw, h * self.sh
        return np.stack([cx - w2 / 2, cy - h2 / 2, w2, h2], axis=1)


def iou_matrix(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """IoU between N and M [x, y, w, h] boxes."""
    ax1, ay1 = a[:, 0:1] + a[:, 2:3], a[:, 1:2] + a[:, 3:4]
    bx1, by1 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax1, bx1) - np.maximum(a[:, 0:1], b[:, 0]), 0, None)
    ih = np.clip(np.minimum(ay1, by1) - np.maximum(a[:, 1:2], b[:, 1]), 0, None)
    inter = iw * ih
    union = a[:, 2:3] * a[:, 3:4] + b[:, 2] * b[:, 3] - inter
    return np.asarray(inter / np.maximum(union, 1e-9), dtype=np.float64)


def match_boxes(detected: NDArray[np.float64], truth: NDArray[np.float64], min_iou: float) -> list[tuple[int, int]]:
    """One-to-one pairs (detected index, truth index) maximising IoU, each pair ≥ ``min_iou``."""
    if len(detected) == 0 or len(truth) == 0:
        return []
    overlap = iou_matrix(detected, truth)
    rows, cols = linear_sum_assignment(-overlap)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if overlap[r, c] >= min_iou]
