"""θ from body keypoints, and its fusion with the net's class probabilities.

Seen from the camera, a person who faces it has their left shoulder and hip on the image's
right (orientation.md: θ = 0), and one with their back to it has them on the left; a person who
faces image-right (θ = 90°) has their nose right of the shoulders' midpoint. In torso lengths
(shoulders' midpoint to hips' midpoint), the shoulder and hip spreads together measure about
``SPREAD_PER_COS`` · cos θ and the nose's offset about ``NOSE_PER_SIN`` · sin θ. Both were fitted
by least squares on 294 simulated-home views (seed 11 of `bench.home`'s trials; the report runs
seed 0), where MoveNet's keypoints alone put θ within 11.5° at the median.

The two cues fail differently: the net swaps front and back on dark clothes; MoveNet takes a
back for a front. On 689 simulated views (seeds 11 and 12) it swapped left and right, which
turns θ into 180° − θ, for 26 % of the people who had their back to the camera and for 2 % of
those who faced it. So the likelihood of the keypoints' angle, given class k, is a mixture:

    L(k) = (1 − f_k) · exp(κ cos(θ_keypoints − 45°k)) + f_k · exp(κ cos(θ_keypoints − (180° − 45°k)))

with f_k running from ``FLIP_FACING`` (k = 0) to ``FLIP_BACK`` (k = 4) as cos 45°k falls. The
net's eight probabilities are multiplied by it and renormalised. On those views κ = 2 lowers the
mean error of the continuous angle from 19.6° (the net alone) to 18.5° and puts 92.2 % of the
people within 45° (90.9 % for the net alone); without the mixture (f = 0) the keypoints' swaps
cost most of that gain (19.1°, 91.3 %). With each person's keypoints found again on their own
crop (``MoveNetDetector(refine_people=…)``), on 788 views of the same seeds, the same parameters
take the mean error from 21.4° (the net alone) to 14.8° and put 94.0 % within 45° (88.8 %); MoveNet
then swaps 12 % of the backs and none of the fronts. Parameters refitted to those keypoints gain
under half a degree, so one set serves both.

κ = 2 is what lowers the mean error most; the κ that makes the fused probabilities most likely
(the smallest mean negative log-likelihood of the true class) is larger: apart from their
left-right swaps, which the mixture carries, the keypoints are seldom far out. On 1,373 views with refined
keypoints (seeds 1, 11, 12, 13 and 14 of `bench.home`, all tuning seeds) it is ``REFINED_KAPPA``:
NLL 0.58 against 0.72 at κ = 2 and 0.98 for the net alone (the net itself is nearly calibrated
there: the best temperature, 0.7, sharpens it and lowers its NLL only to 0.96). On the whole frame's keypoints (886
views, seeds 1, 11, 12) the best κ is 4–6 (NLL 0.74 against 0.81 at κ = 2). A robot that refines
its nearest people (``--detectors.movenet.refine-people 2``) runs with ``--landmarks.keypoint-kappa 6``: on those
tuning seeds it then sees the face after its move in 93.9 % of the trials with a reachable
frontal candidate, against 92.6 % at κ = 2. The default stays 2: the PETS val persons, whose
keypoints are those of small, blurred people seen from above, are the real-data check of both.

Tried, not kept: MoveNet's confidence in the nose and eyes. On the simulated bodies it tells a
front from a back almost perfectly (AUC 0.98, even for the backs whose shoulders MoveNet swaps),
and weighed in as a Gaussian likelihood of that confidence it lifts the tuning seeds' robot to
95–96 %. On the PETS train persons it separates them far less (AUC 0.77–0.80), and weighed in,
with parameters fitted on PETS itself, it lowers the keypoints' own front-or-back accuracy from
87 % to 86 % (to 77–79 % with the simulation's parameters): a property of the renderer's faces,
not of people.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from facing.core.orientation import wrap_deg

SPREAD_PER_COS = 0.8126
NOSE_PER_SIN = 0.2121
DEFAULT_KAPPA = 2.0
REFINED_KAPPA = 6.0  # for keypoints found again on each person's own crop (a robot's nearest people)
FLIP_FACING = 0.02  # how often MoveNet swaps left and right on a person who faces the camera …
FLIP_BACK = 0.26  # … and on one with their back to it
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


def keypoint_likelihood(theta_deg: float, kappa: float = DEFAULT_KAPPA) -> NDArray[np.float64]:
    """L(k) of the module's docstring: how likely keypoints at ``theta_deg`` are for each class."""
    observed = math.radians(theta_deg)
    flip = (FLIP_FACING + FLIP_BACK) / 2 + (FLIP_FACING - FLIP_BACK) / 2 * np.cos(CLASS_CENTRES_RAD)
    straight = np.exp(kappa * np.cos(observed - CLASS_CENTRES_RAD))
    swapped = np.exp(kappa * np.cos(observed - (math.pi - CLASS_CENTRES_RAD)))
    return np.asarray((1 - flip) * straight + flip * swapped, dtype=np.float64)


def fuse(probabilities: NDArray[np.floating], theta_deg: float, kappa: float = DEFAULT_KAPPA) -> NDArray[np.float64]:
    """The eight class probabilities weighed by the keypoints' likelihood, renormalised."""
    weighed = np.asarray(probabilities, dtype=np.float64) * keypoint_likelihood(theta_deg, kappa)
    return np.asarray(weighed / weighed.sum(), dtype=np.float64)
