"""θ from body keypoints, and its fusion with the net's class probabilities.

Seen from the camera, a person who faces it has their left shoulder and hip on the image's
right (orientation.md: θ = 0), and one with their back to it has them on the left; a person who
faces image-right (θ = 90°) has their nose right of the shoulders' midpoint. In torso lengths
(shoulders' midpoint to hips' midpoint), the shoulder and hip spreads together measure about
``SPREAD_PER_COS`` · cos θ and the nose's offset about ``NOSE_PER_SIN`` · sin θ. Both were fitted
by least squares on 294 simulated-home views (seed 11 of `bench.home`'s trials, none of the
report's), where MoveNet's keypoints alone put θ within 11.5° at the median.

The net's eight probabilities are multiplied by a von Mises likelihood around that angle,
exp(κ cos(45°k − θ_keypoints)), and renormalised. On the same views κ = 2 lowered the mean
error of the continuous angle from 23.5° (the net alone) and 25.7° (keypoints alone) to 18.6°.
The two cues fail differently: the net swaps front and back on dark clothes; the keypoints
blur where a side view hides one shoulder behind the other.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from model.orientation import wrap_deg

SPREAD_PER_COS = 0.8126
NOSE_PER_SIN = 0.2121
DEFAULT_KAPPA = 2.0
MIN_SCORE = 0.1  # below this MoveNet is guessing where a joint is
NOSE, LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP = 0, 5, 6, 11, 12
CLASS_CENTRES_RAD = np.radians(np.arange(8) * 45.0)


def keypoint_theta(keypoints: NDArray[np.float64] | tuple[tuple[float, float, float], ...]) -> float | None:
    """θ in degrees, [0, 360), from 17 COCO keypoints (x, y, score) in pixels; None where the
    shoulders, hips or nose are not found or the torso has no length."""
    points = np.asarray(keypoints, dtype=np.float64)
    needed = points[[NOSE, LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP]]
    if needed[:, 2].min() < MIN_SCORE:
        return None
    nose, l_shoulder, r_shoulder, l_hip, r_hip = needed[:, :2]
    shoulders, hips = (l_shoulder + r_shoulder) / 2, (l_hip + r_hip) / 2
    torso = float(np.hypot(*(shoulders - hips)))
    if torso < 1.0:
        return None
    spread = ((l_shoulder[0] - r_shoulder[0]) + (l_hip[0] - r_hip[0])) / torso
    nose_offset = (nose[0] - shoulders[0]) / torso
    return float(wrap_deg(math.degrees(math.atan2(nose_offset / NOSE_PER_SIN, spread / SPREAD_PER_COS))))


def fuse(probabilities: NDArray[np.floating], theta_deg: float, kappa: float = DEFAULT_KAPPA) -> NDArray[np.float64]:
    """The eight class probabilities weighed by a von Mises likelihood of concentration ``kappa``
    around ``theta_deg``, renormalised."""
    likelihood = np.exp(kappa * np.cos(CLASS_CENTRES_RAD - math.radians(theta_deg)))
    weighed = np.asarray(probabilities, dtype=np.float64) * likelihood
    return np.asarray(weighed / weighed.sum(), dtype=np.float64)
