"""Fit how far the 3D landmarks' θ can be trusted, on the PETS train persons.

    python -m facing.bench.fit_landmarks          # about a minute on one core

BlazePose (``service.landmarks``) reads θ for each of the 2,064 walking-labelled boxes of the
PETS09-S2L1 train persons (never the val or reserved persons, never the eye-level dev set); its
error against the walking-direction label is modelled as ``service.landmark_orientation``
describes, a von Mises of concentration κ(h, c) around the label, the same around its front-back
mirror with probability f(h), and a uniform floor u, and the five parameters are fitted by
maximum likelihood. Also printed: ``NET_MAX_HEIGHT_PX``, the 95th percentile of the train
persons' box heights, the tallest real people the orientation net learned from.

Fitted on 2026-12-17: κ_max 11.36, h₀ 63.1 px, f₀ 0.918, h_f 32.7 px, u 0.082 (mean negative
log-likelihood 1.015 per box against 1.838 for a uniform guess). A floor that falls with size
(u₀ / (1 + (h / h_u)²)) fits h_u → ∞: the train persons' outliers do not thin out with size.
The flips do: 21 % at 60 px, 4 % at 150 px.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize
from scipy.special import i0e
from tqdm import tqdm

from facing.core.orientation import circular_difference_deg
from facing.model import pets
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE
from facing.service.perception.landmarks import BodyLandmarker


@dataclass(frozen=True)
class LandmarkTrust:
    kappa_max: float
    height_half_px: float
    flip_max: float
    flip_half_px: float
    floor: float
    net_max_height_px: float
    mean_nll: float
    boxes: int


def landmark_observations(labels: pets.Labels, landmarker: BodyLandmarker) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """θ (NaN where none) and confidence of the landmarks for each labelled box."""
    frames = pets.read_frames(pets.default_video_path(), {int(f) for f in labels.frame})
    thetas, confidences = [], []
    for frame_number, box in tqdm(list(zip(labels.frame, labels.box)), desc="landmarks", unit="box"):
        found = landmarker.landmarks(frames[int(frame_number)], box)
        thetas.append(math.nan if found.theta_deg is None else found.theta_deg)
        confidences.append(found.confidence)
    return np.asarray(thetas), np.asarray(confidences)


def negative_log_likelihood(
    params: NDArray[np.float64],
    error_rad: NDArray[np.float64],
    mirror_error_rad: NDArray[np.float64],
    height: NDArray[np.float64],
    confidence: NDArray[np.float64],
) -> float:
    kappa_max, height_half, flip_max, flip_half, floor = params
    if min(params) <= 0 or flip_max + floor >= 1:
        return 1e9
    kappa = kappa_max * confidence * height**2 / (height**2 + height_half**2)
    flip = flip_max / (1 + (height / flip_half) ** 2)

    def von_mises(error: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.exp(kappa * (np.cos(error) - 1)) / (2 * np.pi * i0e(kappa)), dtype=np.float64)

    density = (1 - flip - floor) * von_mises(error_rad) + flip * von_mises(mirror_error_rad) + floor / (2 * np.pi)
    return float(-np.log(density).mean())


def fit(theta_deg: NDArray[np.float64], confidence: NDArray[np.float64], labels: pets.Labels) -> LandmarkTrust:
    seen = ~np.isnan(theta_deg)
    height = labels.box[seen, 3].astype(np.float64)
    error = np.radians(circular_difference_deg(theta_deg[seen], labels.theta_deg[seen]))
    mirror_error = np.radians(circular_difference_deg(theta_deg[seen], 180.0 - labels.theta_deg[seen]))
    result = minimize(
        negative_log_likelihood,
        np.array([10.0, 60.0, 0.5, 30.0, 0.1]),
        args=(error, mirror_error, height, confidence[seen]),
        method="Nelder-Mead",
        options={"maxiter": 20000, "maxfev": 20000, "xatol": 1e-4, "fatol": 1e-7},
    )
    kappa_max, height_half, flip_max, flip_half, floor = (float(v) for v in result.x)
    net_max = float(np.percentile(labels.box[:, 3], 95))
    return LandmarkTrust(kappa_max, height_half, flip_max, flip_half, floor, net_max, float(result.fun), int(seen.sum()))


def main() -> None:
    labels = pets.split_labels(pets.load_labels(), "train")
    theta, confidence = landmark_observations(labels, BodyLandmarker.load(BUNDLED_BLAZEPOSE))
    print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in asdict(fit(theta, confidence, labels)).items()}, indent=2))


if __name__ == "__main__":
    main()
