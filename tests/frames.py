"""Real test frames: vtest.avi frames and their ground-truth boxes, encoded as a client would."""

from __future__ import annotations

import io
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from facing.core.boxes import iou_matrix as iou
from facing.model import pets

# Ground-truth frame 120: several people walking in the open, none at the border.
FRAME = 120


def encode(rgb: np.ndarray, fmt: str = "JPEG", quality: int = 92) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format=fmt, quality=quality)
    return buffer.getvalue()


@lru_cache(maxsize=8)
def frame_rgb(frame: int = FRAME) -> np.ndarray:
    return pets.read_frames(pets.default_video_path(), {frame})[frame]


@lru_cache(maxsize=4)
def video_jpegs(first: int, last: int, size: tuple[int, int] | None = None, quality: int = 90) -> tuple[bytes, ...]:
    """vtest.avi frames first…last as a client's JPEGs, at the native 768 × 576 or resized to ``size`` (w, h)."""
    frames = pets.read_frames(pets.default_video_path(), set(range(first, last + 1)))
    resized = (frames[f] if size is None else cv2.resize(frames[f], size, interpolation=cv2.INTER_AREA) for f in sorted(frames))
    return tuple(encode(np.ascontiguousarray(rgb), quality=quality) for rgb in resized)


def gt_boxes(frame: int = FRAME, pets_dir: Path | None = None) -> np.ndarray:
    gt = pets.load_ground_truth((pets_dir or pets.default_data_dir()) / "gt.txt")
    return gt.box[gt.frame == frame]


__all__ = ["FRAME", "encode", "frame_rgb", "gt_boxes", "iou", "video_jpegs"]
