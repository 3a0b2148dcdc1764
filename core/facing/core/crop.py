"""Cutting person crops from a frame and turning them into network input.

Training, evaluation and the service all cut crops here, so the net sees at serving time
exactly the pixels it was trained on.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.core.config import ModelConfig

Image = NDArray[np.uint8]  # H × W × 3, RGB


# Box coordinates are clamped to this many pixels before anything is computed from them, so every
# finite box gives integer regions (a 1e308 box would overflow to infinity when scaled by the context).
MAX_COORDINATE = 1e12
# A crop region of up to this many times the frame's area is padded whole and resized, exactly as
# the net was trained. A larger one (a box far bigger than the frame) is cut at the output's size
# instead: the inside part resized to its share of the crop and only that padded, so no box costs
# more memory or time than a small multiple of the image itself.
MAX_REGION_SCALE = 2


def crop_region(box: NDArray[np.float64] | tuple[float, float, float, float], config: ModelConfig) -> tuple[int, int, int, int]:
    """The integer pixel region [x0, y0, x1, y1) that the crop of ``box`` is cut from."""
    x, y, w, h = (min(max(float(v), -MAX_COORDINATE), MAX_COORDINATE) for v in box)
    cx, cy = x + w / 2.0, y + h / 2.0
    if config.crop_mode == "square":
        w = h = max(w, h)
    w, h = w * config.crop_context, h * config.crop_context
    x0, y0 = int(np.floor(cx - w / 2.0 + 0.5)), int(np.floor(cy - h / 2.0 + 0.5))
    # Sizes are rounded on their own, so a box's crop never grows by a pixel with its position.
    return x0, y0, x0 + max(1, int(round(w))), y0 + max(1, int(round(h)))


@dataclass(frozen=True)
class Span:
    """One axis of a crop region against an image axis of ``size`` pixels: the image pixels
    [start, stop) it takes, and how many copies of the edge pixel go before and after them."""

    start: int
    stop: int
    before: int
    after: int

    @classmethod
    def of(cls, lo: int, hi: int, size: int) -> Span:
        # At least one image pixel: a region past the edge repeats the edge pixel, as padding does.
        start = min(max(lo, 0), size - 1)
        stop = max(min(hi, size), start + 1)
        before = min(max(start - lo, 0), (hi - lo) - (stop - start))
        return cls(start, stop, before, (hi - lo) - (stop - start) - before)

    def scaled(self, target: int) -> Span:
        """The same span shrunk to ``target`` pixels in all (the image part to at least one)."""
        total = self.before + (self.stop - self.start) + self.after
        if target >= total:
            return self
        inside = min(target, max(1, round((self.stop - self.start) * target / total)))
        before = min(round(self.before * target / total), target - inside)
        return Span(0, inside, before, target - inside - before)


def cut_crop(image: Image, box: NDArray[np.float64] | tuple[float, float, float, float], config: ModelConfig) -> Image:
    """One input_size × input_size RGB crop; parts outside the frame repeat its edge pixels.

    Every finite box gives a crop, even one wholly outside the frame (it repeats the nearest edge),
    and its cost is bounded by the image's size, not the box's (``MAX_REGION_SCALE``).
    """
    height, width = image.shape[:2]
    size = config.input_size
    x0, y0, x1, y1 = crop_region(box, config)
    across, down = Span.of(x0, x1, width), Span.of(y0, y1, height)
    inside = image[down.start : down.stop, across.start : across.stop]
    if (x1 - x0) * (y1 - y0) > MAX_REGION_SCALE * max(width * height, size * size):
        across, down = across.scaled(size), down.scaled(size)
        shrunk = cv2.resize(inside, (across.stop, down.stop), interpolation=cv2.INTER_AREA)
        inside = np.asarray(shrunk, dtype=np.uint8).reshape(down.stop, across.stop, -1)
    padded = cv2.copyMakeBorder(
        inside, top=down.before, bottom=down.after, left=across.before, right=across.after, borderType=cv2.BORDER_REPLICATE
    )
    if padded.shape[:2] != (size, size):
        padded = cv2.resize(padded, (size, size), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(padded.reshape(size, size, -1), dtype=np.uint8)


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
