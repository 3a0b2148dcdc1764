"""Cutting person crops from a frame and turning them into network input.

Training, evaluation and the service all cut crops here, so the net sees at serving time
exactly the pixels it was trained on.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from numpy.typing import NDArray

from model.config import ModelConfig

Image = NDArray[np.uint8]  # H × W × 3, RGB


def crop_region(box: NDArray[np.float64] | tuple[float, float, float, float], config: ModelConfig) -> tuple[int, int, int, int]:
    """The integer pixel region [x0, y0, x1, y1) that the crop of ``box`` is cut from."""
    x, y, w, h = (float(v) for v in box)
    cx, cy = x + w / 2.0, y + h / 2.0
    if config.crop_mode == "square":
        w = h = max(w, h)
    w, h = w * config.crop_context, h * config.crop_context
    x0, y0 = int(np.floor(cx - w / 2.0 + 0.5)), int(np.floor(cy - h / 2.0 + 0.5))
    # Sizes are rounded on their own, so a box's crop never grows by a pixel with its position.
    return x0, y0, x0 + max(1, int(round(w))), y0 + max(1, int(round(h)))


def cut_crop(image: Image, box: NDArray[np.float64] | tuple[float, float, float, float], config: ModelConfig) -> Image:
    """One input_size × input_size RGB crop; parts outside the frame repeat its edge pixels."""
    height, width = image.shape[:2]
    x0, y0, x1, y1 = crop_region(box, config)
    inside = image[max(0, y0) : max(0, min(height, y1)), max(0, x0) : max(0, min(width, x1))]
    if inside.size == 0:
        raise ValueError(f"box {list(box)} lies outside the {width}×{height} image")
    padded = cv2.copyMakeBorder(
        inside,
        top=max(0, -y0),
        bottom=max(0, y1 - height),
        left=max(0, -x0),
        right=max(0, x1 - width),
        borderType=cv2.BORDER_REPLICATE,
    )
    size = config.input_size
    return np.ascontiguousarray(cv2.resize(padded, (size, size), interpolation=cv2.INTER_AREA), dtype=np.uint8)


def cut_whole(image: Image, config: ModelConfig) -> Image:
    """An image that already is a person crop, used whole: the crop policy's context is for
    detector boxes, not for crops someone has cut already."""
    height, width = image.shape[:2]
    return cut_crop(image, (0.0, 0.0, float(width), float(height)), dataclasses.replace(config, crop_context=1.0))


def cut_crops(image: Image, boxes: NDArray[np.float64], config: ModelConfig) -> NDArray[np.uint8]:
    """N × S × S × 3 crops for N boxes [x, y, w, h]."""
    size = config.input_size
    if len(boxes) == 0:
        return np.zeros((0, size, size, 3), dtype=np.uint8)
    return np.stack([cut_crop(image, box, config) for box in boxes])


def to_network_input(crops: NDArray[np.uint8], config: ModelConfig) -> NDArray[np.float32]:
    """N × S × S × 3 uint8 RGB crops → N × 3 × S × S float32, normalised as the config says."""
    x: NDArray[np.float32] = crops.astype(np.float32) / np.float32(255.0)
    if config.normalisation == "per_image":
        mean = x.mean(axis=(1, 2, 3), keepdims=True)
        # TensorFlow's floor on the deviation keeps a flat crop finite (it maps to all zeros).
        floor = np.float32(1.0 / np.sqrt(max(1, x[0].size)))
        x = np.asarray((x - mean) / np.maximum(x.std(axis=(1, 2, 3), keepdims=True), floor), dtype=np.float32)
    else:
        mean_rgb = np.asarray(config.mean, dtype=np.float32)
        std_rgb = np.asarray(config.std, dtype=np.float32)
        x = np.asarray((x - mean_rgb) / std_rgb, dtype=np.float32)
    return np.ascontiguousarray(x.transpose(0, 3, 1, 2))
