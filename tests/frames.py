"""Real test frames: vtest.avi frames and their ground-truth boxes, encoded as a client would."""

from __future__ import annotations

import io
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image

from model import pets

# Ground-truth frame 120: several people walking in the open, none at the border.
FRAME = 120


def encode(rgb: np.ndarray, fmt: str = "JPEG", quality: int = 92) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format=fmt, quality=quality)
    return buffer.getvalue()


@lru_cache(maxsize=8)
def frame_rgb(frame: int = FRAME) -> np.ndarray:
    return pets.read_frames(pets.default_video_path(), {frame})[frame]


def gt_boxes(frame: int = FRAME, pets_dir: Path | None = None) -> np.ndarray:
    gt = pets.load_ground_truth((pets_dir or pets.default_data_dir()) / "gt.txt")
    return gt.box[gt.frame == frame]


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU matrix between N and M [x, y, w, h] boxes."""
    ax0, ay0, ax1, ay1 = a[:, 0:1], a[:, 1:2], a[:, 0:1] + a[:, 2:3], a[:, 1:2] + a[:, 3:4]
    bx0, by0, bx1, by1 = b[:, 0], b[:, 1], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    inter = np.clip(np.minimum(ax1, bx1) - np.maximum(ax0, bx0), 0, None) * np.clip(np.minimum(ay1, by1) - np.maximum(ay0, by0), 0, None)
    union = a[:, 2:3] * a[:, 3:4] + b[:, 2] * b[:, 3] - inter
    return np.asarray(inter / np.maximum(union, 1e-9))
