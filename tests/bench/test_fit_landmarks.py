"""The landmarks' trust parameters the service uses are what the fit on the PETS train persons gives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.bench.fit_landmarks import fit, landmark_observations
from facing.model import pets
from facing.service.perception import landmark_orientation as lo
from facing.service.perception.bundled import BUNDLED_BLAZEPOSE
from facing.service.perception.landmarks import BodyLandmarker


@pytest.mark.slow
def test_the_service_parameters_are_the_fitted_ones(video_path: Path) -> None:
    labels = pets.split_labels(pets.load_labels(), "train")
    assert not np.isin(labels.person, pets.VAL_PERSONS).any()
    theta, confidence = landmark_observations(labels, BodyLandmarker.load(BUNDLED_BLAZEPOSE))
    fitted = fit(theta, confidence, labels)
    assert fitted.boxes == len(labels)
    assert fitted.mean_nll < 0.6 * np.log(2 * np.pi)  # far better than a uniform guess
    for served, refitted in [
        (lo.KAPPA_MAX, fitted.kappa_max),
        (lo.HEIGHT_HALF_PX, fitted.height_half_px),
        (lo.FLIP_MAX, fitted.flip_max),
        (lo.FLIP_HALF_PX, fitted.flip_half_px),
        (lo.FLOOR, fitted.floor),
        (lo.NET_MAX_HEIGHT_PX, fitted.net_max_height_px),
    ]:
        assert refitted == pytest.approx(served, rel=0.02), (served, refitted)


def test_a_fit_finds_the_spread_it_is_given() -> None:
    rng = np.random.default_rng(3)
    n = 3000
    truth = rng.uniform(0, 360, n)
    height = rng.uniform(60, 400, n)
    kappa = 12.0 * height**2 / (height**2 + 70.0**2)
    observed = (truth + np.degrees(rng.vonmises(0.0, kappa))) % 360
    labels = pets.Labels(
        frame=np.zeros(n, dtype=np.int64),
        person=np.zeros(n, dtype=np.int64),
        box=np.stack([np.zeros(n), np.zeros(n), height / 2, height], axis=1),
        theta_deg=truth,
        label=np.zeros(n, dtype=np.int64),
        speed_mps=np.ones(n),
    )
    fitted = fit(observed, np.ones(n), labels)
    assert fitted.kappa_max == pytest.approx(12.0, rel=0.15)
    assert fitted.height_half_px == pytest.approx(70.0, rel=0.25)
    assert fitted.floor < 0.02 and fitted.flip_max / (1 + (100 / fitted.flip_half_px) ** 2) < 0.02
