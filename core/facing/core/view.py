"""The camera's height found from the people in a frame, when no camera model is given (V2, docs/variants.md).

Single-view metrology: people standing on one floor, seen by a camera with little roll, have box
heights h (pixels) that grow linearly with their foot point's row y: h = a (y − y_horizon), where
a is a person's height over the camera's height. A frame with enough people spread in depth gives a
least-squares line, and from it the camera's height (``PERSON_HEIGHT_M`` / a) and the horizon's row.
Pure numpy; the constants are the ones declared with V2.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

PERSON_HEIGHT_M = 1.7  # an adult's height: what turns the slope into metres
MIN_PEOPLE = 3
MIN_FOOT_SPREAD = 0.1  # of the tallest box's height: foot points this far apart in the image, at least
MIN_R2 = 0.7  # the line must explain this much of the heights' variance
MAX_CAMERA_HEIGHT_M = 20.0  # above it the slope is too flat to trust (a row of people at one depth)
WINDOW_FRAMES = 150  # V3: a stream's evidence is its last this many frames' people (10 s at 15 fps)


@dataclass(frozen=True)
class ViewEstimate:
    """What the people of a frame say of the camera: its height above the floor, the image row
    of the horizon, and how many people said it (with the line's R²)."""

    camera_height_m: float
    horizon_y: float
    people: int
    r2: float


def estimate_view(boxes: ArrayLike) -> ViewEstimate | None:
    """The camera's height and horizon from people's boxes (N × [x, y, w, h] pixels); None where
    they cannot say: too few people, too little spread in depth, a line that does not fit, or a
    slope that is not positive."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    b = b[np.all(np.isfinite(b), axis=1) & (b[:, 3] > 0)]
    if len(b) < MIN_PEOPLE:
        return None
    foot, height = b[:, 1] + b[:, 3], b[:, 3]
    if np.ptp(foot) < MIN_FOOT_SPREAD * height.max():
        return None
    slope, intercept = np.polyfit(foot, height, 1)
    spread = float(np.sum((height - height.mean()) ** 2))
    r2 = 1.0 - float(np.sum((height - (slope * foot + intercept)) ** 2)) / spread if spread > 0 else 0.0
    if slope <= 0 or r2 < MIN_R2:
        return None
    camera_height = PERSON_HEIGHT_M / float(slope)
    if camera_height > MAX_CAMERA_HEIGHT_M:
        return None
    return ViewEstimate(round(camera_height, 3), round(float(-intercept / slope), 1), len(b), round(r2, 3))


class ViewEvidence:
    """A stream's people over its last ``frames`` frames (V3): the boxes the line of
    ``estimate_view`` is fitted to, so that people walking in depth over time say what one frame
    cannot. Bounded: at most ``frames`` frames are kept, and a change of the frames' size (another
    camera, or another scale) starts afresh."""

    def __init__(self, frames: int = WINDOW_FRAMES) -> None:
        if frames < 1:
            raise ValueError(f"a view's window holds at least one frame, got {frames}")
        self.window: deque[NDArray[np.float64]] = deque(maxlen=frames)
        self.size: tuple[int, int] | None = None

    def add(self, boxes: ArrayLike, size: tuple[int, int]) -> None:
        """A frame's people (N × [x, y, w, h] pixels) in a frame ``size`` (width, height) pixels."""
        if size != self.size:
            self.window.clear()
            self.size = size
        self.window.append(np.asarray(boxes, dtype=np.float64).reshape(-1, 4).copy())

    def boxes(self, size: tuple[int, int]) -> NDArray[np.float64]:
        """The window's boxes, for a frame of ``size``; none where the window's frames had another size."""
        if size != self.size or not self.window:
            return np.zeros((0, 4))
        return np.concatenate(list(self.window))

    @property
    def frames(self) -> int:
        return len(self.window)
