"""What a learned orientation head reads of one person, as the trainer and the service both build it.

The layout (``head_features``): the 3D landmarks (world and image, visibility, presence), the net's
eight probabilities and the box's size; ``mirror_features`` is the same person seen in a mirror (the
image flipped left–right: x flipped with left and right swapped, the net's classes k ↔ (8 − k) mod 8,
so θ ↔ 360° − θ by ``../shared/docs/orientation.md``); ``appearance_crop`` is the box as H2's CNN sees
it. Numpy only: the service builds these without torch, the trainer (``facing.model.head``) with it.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

LANDMARKS = 33
# BlazePose's landmarks with left and right swapped: nose; eyes (inner, centre, outer), ears, mouth;
# shoulders, elbows, wrists, pinkies, index fingers, thumbs, hips, knees, ankles, heels, toes.
MIRRORED_LANDMARKS = np.array([0, 4, 5, 6, 1, 2, 3, 8, 7, 10, 9] + [i + 1 if i % 2 else i - 1 for i in range(11, 33)])
MIRRORED_CLASSES = np.array([(8 - k) % 8 for k in range(8)])
# The layout of one person's features: world x, y, z; image x, y within the box; visibility.
WORLD, IMAGE, VISIBILITY = slice(0, 99), slice(99, 165), slice(165, 198)
PRESENCE, NET, BOX = 198, slice(199, 207), slice(207, 209)
FEATURES = 209


def head_features(
    world: NDArray[np.floating],
    image_xy: NDArray[np.floating],
    visibility: NDArray[np.floating],
    presence: float,
    net_probabilities: NDArray[np.floating],
    box: Sequence[float],
) -> NDArray[np.float32]:
    """One person's features: the world landmarks (metres, hips at the origin, x right), the image
    landmarks in the box's own frame (0…1 across and down), their visibility, the presence, the
    net's probabilities, and the box's height (log of pixels over 100) and aspect (width / height)."""
    x, y, w, h = (float(v) for v in box)
    inside = (np.asarray(image_xy, dtype=np.float64) - [x, y]) / [max(w, 1.0), max(h, 1.0)]
    return np.concatenate(
        [
            np.asarray(world, dtype=np.float64).reshape(-1),
            inside.reshape(-1),
            np.asarray(visibility, dtype=np.float64).reshape(-1),
            [float(presence)],
            np.asarray(net_probabilities, dtype=np.float64).reshape(-1),
            [np.log(max(h, 1.0) / 100.0), w / max(h, 1.0)],
        ]
    ).astype(np.float32)


def mirror_features(features: NDArray[np.float32]) -> NDArray[np.float32]:
    """The features the same person would give seen in a mirror (rows of ``features``)."""
    out = np.array(features, dtype=np.float32, copy=True)
    n = len(out)
    world = out[:, WORLD].reshape(n, LANDMARKS, 3)[:, MIRRORED_LANDMARKS].copy()
    world[:, :, 0] *= -1.0
    image = out[:, IMAGE].reshape(n, LANDMARKS, 2)[:, MIRRORED_LANDMARKS].copy()
    image[:, :, 0] = 1.0 - image[:, :, 0]
    out[:, WORLD] = world.reshape(n, -1)
    out[:, IMAGE] = image.reshape(n, -1)
    out[:, VISIBILITY] = out[:, VISIBILITY][:, MIRRORED_LANDMARKS]
    out[:, NET] = out[:, NET][:, MIRRORED_CLASSES]
    return out


# H2's crop: the person's box, stretched to this width × height (docs/variants.md).
CROP_WIDTH, CROP_HEIGHT = 64, 128


def appearance_crop(image: NDArray[np.uint8], box: Sequence[float]) -> NDArray[np.uint8]:
    """The person's box (``[x, y, w, h]`` pixels) at ``CROP_WIDTH`` × ``CROP_HEIGHT``, its parts past
    the frame's edge filled by repeating the edge (as the net's own crops are)."""
    x, y, w, h = (float(v) for v in box)
    x0, y0 = int(np.floor(x)), int(np.floor(y))
    x1, y1 = max(x0 + 1, int(np.ceil(x + w))), max(y0 + 1, int(np.ceil(y + h)))
    rows = np.clip(np.arange(y0, y1), 0, image.shape[0] - 1)
    cols = np.clip(np.arange(x0, x1), 0, image.shape[1] - 1)
    cut = image[rows[:, None], cols[None, :]]
    return np.asarray(cv2.resize(cut, (CROP_WIDTH, CROP_HEIGHT), interpolation=cv2.INTER_AREA), dtype=np.uint8)


def crop_input(crops: NDArray[np.uint8]) -> NDArray[np.float32]:
    """N crops (N × H × W × 3 RGB bytes) as the head's N × 3 × H × W input in 0…1, for the
    trainer and the service alike."""
    return np.ascontiguousarray(np.asarray(crops, dtype=np.float32).transpose(0, 3, 1, 2) / np.float32(255.0))
