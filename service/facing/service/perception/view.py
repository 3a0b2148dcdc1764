"""How a frame's view was taken: the camera model given, estimated from its people, or eye level assumed.

The route weighs the net beside the landmarks for small people seen from above
(``landmark_orientation``); this says whether a frame is seen so, and why, for the answer to report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from facing.core.geometry import CameraModel
from facing.core.view import ViewEvidence, estimate_view
from facing.service.perception.landmark_orientation import ELEVATED_CAMERA_M, elevated_view

ViewSource = Literal["given", "estimated", "assumed"]


@dataclass(frozen=True)
class View:
    source: ViewSource  # a camera model given; estimated from the frame's people; or eye level assumed
    elevated: bool  # seen from above: the camera 2.5 m up or higher
    camera_height_m: float | None = None  # the given or estimated height; None where assumed
    horizon_y: float | None = None  # the estimate's horizon row, pixels; None unless estimated
    people: int | None = None  # the people (boxes) the estimate came from
    frames: int | None = None  # the frames they were seen in: 1 for a frame alone, more over a stream (V3)


EYE_LEVEL = View("assumed", False)


def frame_view(
    camera: CameraModel | None, boxes: ArrayLike, estimate: bool, earlier: ViewEvidence | None = None, size: tuple[int, int] = (0, 0)
) -> View:
    """The view a frame of ``size`` (width, height) is read with: a given ``camera`` wins; else,
    where ``estimate`` is on and the people's boxes say (``core.view.estimate_view``), with the
    people of a stream's ``earlier`` frames of that size beside them (V3), the estimate; else eye level."""
    if camera is not None:
        return View("given", elevated_view(camera), float(camera.height_m))
    if not estimate:
        return EYE_LEVEL
    evidence = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    frames = 1
    if earlier is not None and earlier.size == size:
        evidence = np.concatenate([evidence, earlier.boxes(size)])
        frames += earlier.frames
    found = estimate_view(evidence)
    if found is None:
        return EYE_LEVEL
    elevated = found.camera_height_m >= ELEVATED_CAMERA_M
    return View("estimated", elevated, found.camera_height_m, found.horizon_y, found.people, frames)
