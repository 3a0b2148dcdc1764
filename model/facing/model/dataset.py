"""Crops of labelled people, ready for training and evaluation (numpy, no torch).

Each labelled box is cut once as the service would cut it and, for training, a few more
times from a jittered box, because the service's detector boxes are never the ground truth's.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from facing.core.config import ModelConfig
from facing.core.crop import cut_crop
from facing.model.pets import Labels, default_video_path, read_frames


@dataclass(frozen=True)
class CropSet:
    """N crops (N × S × S × 3 uint8 RGB) with class labels and θ in degrees."""

    images: NDArray[np.uint8]
    labels: NDArray[np.int64]
    theta_deg: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.labels.shape[0])


def jitter_boxes(
    boxes: NDArray[np.float64], copies: int, rng: np.random.Generator, shift: float = 0.08, scale: float = 0.12
) -> NDArray[np.float64]:
    """``copies`` jittered versions of each box: centre moved by up to ``shift`` of its size, sides scaled by up to ±``scale``."""
    repeated = np.repeat(boxes, copies, axis=0)
    x, y, w, h = repeated.T
    cx = x + w / 2 + rng.uniform(-shift, shift, len(w)) * w
    cy = y + h / 2 + rng.uniform(-shift, shift, len(h)) * h
    factor = np.exp(rng.uniform(np.log(1 - scale), np.log(1 + scale), len(w)))
    aspect = np.exp(rng.uniform(np.log(1 - scale / 2), np.log(1 + scale / 2), len(w)))
    w2, h2 = w * factor * aspect, h * factor / aspect
    return np.stack([cx - w2 / 2, cy - h2 / 2, w2, h2], axis=1)


def cache_dir() -> Path:
    return Path(os.environ.get("FACING_CACHE_DIR", Path.home() / ".cache" / "facing"))


def build_crop_set(labels: Labels, config: ModelConfig, jitter_copies: int = 0, seed: int = 0, video_path: Path | None = None) -> CropSet:
    """Crops of every labelled box, plus ``jitter_copies`` jittered crops of each; cached on disk."""
    video = video_path or default_video_path()
    key = hashlib.sha256(
        f"{config.to_json()}|{jitter_copies}|{seed}|{labels.frame.tobytes().hex()}|{labels.box.tobytes().hex()}".encode()
    ).hexdigest()[:16]
    cached = cache_dir() / f"crops-{key}.npz"
    if cached.is_file():
        with np.load(cached) as data:
            return CropSet(data["images"], data["labels"], data["theta_deg"])

    rng = np.random.default_rng(seed)
    copies = 1 + jitter_copies
    boxes = np.repeat(labels.box, copies, axis=0)
    if jitter_copies:
        jittered = jitter_boxes(labels.box, jitter_copies, rng).reshape(len(labels), jitter_copies, 4)
        boxes = np.concatenate([labels.box[:, None, :], jittered], axis=1).reshape(-1, 4)
    frames_of_rows = np.repeat(labels.frame, copies)
    frames = read_frames(video, set(int(f) for f in np.unique(labels.frame)))
    images = np.stack(
        [
            cut_crop(frames[int(f)], box, config)
            for f, box in tqdm(zip(frames_of_rows, boxes), total=len(boxes), desc="cutting crops", leave=False)
        ]
    )
    crop_set = CropSet(images, np.repeat(labels.label, copies), np.repeat(labels.theta_deg, copies))
    cached.parent.mkdir(parents=True, exist_ok=True)
    tmp = cached.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, images=crop_set.images, labels=crop_set.labels, theta_deg=crop_set.theta_deg)
    tmp.replace(cached)
    return crop_set
