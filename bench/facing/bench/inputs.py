"""What several benchmarks measure on, and where: PETS09-S2L1's frames, JPEGs of them, the machine."""

from __future__ import annotations

import os
import platform
from typing import Any

import cv2
import numpy as np

from facing.model import pets


def machine() -> dict[str, Any]:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }


def pets_every(every: int) -> tuple[pets.GroundTruth, dict[int, np.ndarray]]:
    """PETS09-S2L1's ground truth and every ``every``-th frame of its video."""
    gt = pets.load_ground_truth(pets.default_data_dir() / "gt.txt")
    return gt, pets.read_frames(pets.default_video_path(), set(range(1, int(gt.frame.max()) + 1, every)))


def stream_jpegs(frames: dict[int, np.ndarray], size: tuple[int, int], count: int = 40) -> list[bytes]:
    """``count`` consecutive frames at ``size`` (w, h) as JPEG; at the native size, as recorded."""
    chosen = [frames[f] for f in sorted(frames)[:count]]
    resized = [f if f.shape[1::-1] == size else cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in chosen]
    return [cv2.imencode(".jpg", cv2.cvtColor(f, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes() for f in resized]
