"""facing.model.confidence: the fits find known calibrations, and leave one source out leaves it out."""

from __future__ import annotations

import numpy as np
import pytest

from facing.core.calibration import SCORE_NAMES, ConfidenceCalibration, tempered
from facing.model.confidence import fit_logistic, fit_temperature, leave_one_source_out


def test_the_temperature_that_made_the_labels_is_found() -> None:
    rng = np.random.default_rng(0)
    sharp = rng.dirichlet(np.full(8, 0.3), 4000)
    truth = tempered(sharp, 2.0)  # the labels are drawn from these, so the net's answers are too sure
    labels = np.array([rng.choice(8, p=p) for p in truth])
    assert fit_temperature(sharp, labels).temperature == pytest.approx(2.0, rel=0.1)


def test_a_logistic_model_of_rightness_is_recovered_from_its_own_draws() -> None:
    rng = np.random.default_rng(1)
    scores = rng.normal(size=(6000, len(SCORE_NAMES))) * [1, 0.2, 0.5, 0.3, 0.6, 0.4] + [0, 0.3, 0.5, 0.4, 0, 5]
    weights, bias = np.array([0.8, 1.5, -0.5, 1.2, 0.4, 0.3]), -1.2
    right = rng.uniform(size=6000) < 1 / (1 + np.exp(-(scores @ weights + bias)))
    fitted = fit_logistic(scores, right)
    assert fitted.kind == "K2"

    def chance(w: np.ndarray, b: float) -> np.ndarray:
        return 1 / (1 + np.exp(-(scores @ w + b)))

    # the chance of being right it gives an answer is, on average, the one that drew it within two points
    assert np.abs(chance(np.asarray(fitted.weights), fitted.bias) - chance(weights, bias)).mean() < 0.02
    assert np.sign(fitted.weights).tolist() == np.sign(weights).tolist()
    with pytest.raises(ValueError, match="one score"):
        fit_logistic(scores[:, :3], right)


def test_leave_one_source_out_never_fits_on_the_source_it_answers_for() -> None:
    sources = ["a", "a", "b", "c", "c", "c"]
    fitted_on: list[list[int]] = []

    def fit(index: np.ndarray) -> ConfidenceCalibration:
        fitted_on.append(sorted(index.tolist()))
        return ConfidenceCalibration("K1", temperature=float(len(index)))

    out = leave_one_source_out(sources, fit, lambda calibration, index: np.full(len(index), calibration.temperature))
    assert fitted_on == [[2, 3, 4, 5], [0, 1, 3, 4, 5], [0, 1, 2]]
    assert out.tolist() == [4, 4, 5, 3, 3, 3]
