"""Client-given person boxes: parsed, checked and refused with a reason."""

from __future__ import annotations

import json
import math

import numpy as np
from numpy.typing import NDArray

from service.errors import InvalidBoxes


def parse_boxes(text: str, width: int, height: int, max_boxes: int) -> NDArray[np.float64]:
    """A JSON list of ``[x, y, w, h]`` pixel boxes → N × 4 array.

    A box may reach past the frame's edge (the crop repeats edge pixels there, as detectors'
    boxes often do) but must overlap the image and have a positive size.
    """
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
        if x >= width or y >= height or x + w <= 0 or y + h <= 0:
            raise InvalidBoxes(f"box {i} {box} lies outside the {width}×{height} image")
        boxes[i] = (x, y, w, h)
    return boxes
