"""The 3D landmarks' θ weighed into the net's class probabilities, by how far each can be trusted.

BlazePose's torso θ (``service.landmarks``) is an observation with an error that depends on how
large the person is in the frame and how sure the model is of the shoulders. Its likelihood
given class k is a mixture: a von Mises around the class centre, the same around the front-back
mirror (180° − 45°k: a model that takes a back for a front keeps the side and swaps the depth),
and a floor for landmarks that are simply wrong:

    L(k) = (1 − f − u) · exp(κ (cos(θ_L − 45°k) − 1)) + f · exp(κ (cos(θ_L − (180° − 45°k)) − 1)) + u
    κ = KAPPA_MAX · c · h² / (h² + HEIGHT_HALF_PX²),   f = FLIP_MAX / (1 + (h / FLIP_HALF_PX)²)

for the landmarks' confidence c and the person's box height h in pixels: a 70 px pedestrian gets
κ ≈ 6 with a one-in-six chance of a flip, a 300 px person κ ≈ 11 and 1 %. The parameters are the
landmarks' own errors, fitted by maximum likelihood on the 2,064 boxes of the PETS train persons
(``python -m facing.bench.fit_landmarks``, which says how well).

The net is weighed in only where it knows the people: seen from above their heads, as on the
PETS camera it was trained on (``elevated_view``: a camera model mounted at least
``ELEVATED_CAMERA_M`` up), and up to ``NET_MAX_HEIGHT_PX``, the 95th percentile of the train
persons' heights. Elsewhere, where the landmarks answer, the net's probabilities are left out:
at eye level its 32 × 32 crop is near chance at every size (on the eye-level dev set's 330 people,
19.7 % top-1 alone; 33 % of the 30 people ≤ 119 px), and weighing it in for small people, as an
earlier rule did at every view, cost them (60.0 % against 66.7 % there, 31 % against 50 % on an
independent set). ``docs/variants.md`` has the question as declared and measured: on the dev set
the rule "landmarks decide wherever they answer" read 65.8 % top-1 against 65.2 % for the height
rule alone, leave-one-source-out 65.2 % (25 of 26 folds chose it); on the PETS val persons, where
the camera is 7 m up, the height rule reads 66.7 % against 63.7 %, so it is kept there.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from facing.core.geometry import CameraModel

# Fitted by `python -m facing.bench.fit_landmarks` on the PETS train persons (2026-12-17).
KAPPA_MAX = 11.36
HEIGHT_HALF_PX = 63.1
FLIP_MAX = 0.918
FLIP_HALF_PX = 32.7
FLOOR = 0.082
NET_MAX_HEIGHT_PX = 118.7
CLASS_CENTRES_RAD = np.radians(np.arange(8) * 45.0)
# Above people's heads (PETS's camera: 7 m) rather than a robot's (0.5–1.8 m): declared in
# docs/variants.md before it was measured, not fitted.
ELEVATED_CAMERA_M = 2.5


def landmark_kappa(confidence: float, height_px: float) -> float:
    """How concentrated the landmarks' θ is around the truth for this person."""
    h2 = max(float(height_px), 0.0) ** 2
    return float(KAPPA_MAX * max(0.0, min(1.0, confidence)) * h2 / (h2 + HEIGHT_HALF_PX**2))


def landmark_flip(height_px: float) -> float:
    """How likely the landmarks swap front and back for a person this tall."""
    return float(FLIP_MAX / (1.0 + (max(float(height_px), 0.0) / FLIP_HALF_PX) ** 2))


def landmark_likelihood(theta_deg: float, confidence: float, height_px: float) -> NDArray[np.float64]:
    """L(k) of the module's docstring, for the eight classes."""
    kappa, flip = landmark_kappa(confidence, height_px), landmark_flip(height_px)
    observed = math.radians(theta_deg)
    straight = np.exp(kappa * (np.cos(observed - CLASS_CENTRES_RAD) - 1.0))
    mirrored = np.exp(kappa * (np.cos(observed - (math.pi - CLASS_CENTRES_RAD)) - 1.0))
    return np.asarray((1.0 - flip - FLOOR) * straight + flip * mirrored + FLOOR, dtype=np.float64)


def elevated_view(camera: CameraModel | None) -> bool:
    """Whether the camera sees people from above their heads, as the net's training camera did;
    without a camera model, a robot's eye level is assumed."""
    return camera is not None and camera.height_m >= ELEVATED_CAMERA_M


def net_is_weighed_in(height_px: float, elevated: bool) -> bool:
    """Whether the net's probabilities count beside the landmarks for a person this tall, in an
    elevated view or not (the module's docstring)."""
    return elevated and float(height_px) <= NET_MAX_HEIGHT_PX


def fuse_landmarks(probabilities: NDArray[np.floating], theta_deg: float, confidence: float, height_px: float) -> NDArray[np.float64]:
    """Class probabilities (the net's where ``net_is_weighed_in``, with any keypoints weighed in;
    else uniform, with the keypoints) times the landmarks' likelihood, renormalised."""
    weighed = np.asarray(probabilities, dtype=np.float64) * landmark_likelihood(theta_deg, confidence, height_px)
    return np.asarray(weighed / weighed.sum(), dtype=np.float64)


def track_weight(sources: tuple[str, ...], height_px: float, landmarks_on: bool, elevated: bool = False) -> float:
    """How far a stream's answer for this person should move their track's smoothed θ: not at all
    where the landmarks are on but were not read for them this frame (a stream reads them in turn)
    and the answer is the net's alone where it would not have counted beside them (eye level, or
    someone taller than it knows); there it is near chance, and the track carries what the
    landmarks last said. Fully otherwise."""
    if landmarks_on and "landmarks" not in sources and "keypoints" not in sources and not net_is_weighed_in(height_px, elevated):
        return 0.0
    return 1.0
