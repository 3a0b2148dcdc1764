"""facing.core.calibration: tempering keeps the answer, and the measures read known cases right."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.core.calibration import (
    SCORE_NAMES,
    ConfidenceCalibration,
    confidence_score,
    negative_log_likelihood,
    reliability,
    risk_coverage,
    tempered,
    with_confidence,
)


@given(st.lists(st.floats(0.001, 1.0), min_size=8, max_size=8), st.floats(0.1, 10.0))
def test_tempering_keeps_the_order_of_the_classes_and_sums_to_one(weights: list[float], temperature: float) -> None:
    p = np.asarray(weights) / np.sum(weights)
    t = tempered(p, temperature)
    assert t.sum() == pytest.approx(1.0) and p[np.argmax(t)] == pytest.approx(p.max())  # tied classes may trade places
    if temperature > 1:
        assert t.max() <= p.max() + 1e-12  # flatter
    else:
        assert t.max() >= p.max() - 1e-12  # sharper


def test_a_temperature_of_one_changes_nothing_and_none_is_refused() -> None:
    p = np.array([0.5, 0.3, 0.2])
    np.testing.assert_allclose(tempered(p, 1.0), p)
    with pytest.raises(ValueError, match="positive"):
        tempered(p, 0.0)


def test_answers_right_as_often_as_they_say_have_no_calibration_error() -> None:
    rng = np.random.default_rng(0)
    confidence = rng.uniform(0.2, 1.0, 200_000)
    correct = rng.uniform(0, 1, confidence.shape) < confidence
    assert reliability(confidence, correct).expected_calibration_error < 0.01
    overconfident = rng.uniform(0, 1, confidence.shape) < confidence - 0.15
    assert reliability(confidence, overconfident).expected_calibration_error == pytest.approx(0.15, abs=0.01)


def test_deciles_hold_equal_shares_in_order_of_confidence() -> None:
    r = reliability(np.linspace(0, 1, 100), np.r_[np.zeros(50), np.ones(50)])
    assert r.count.tolist() == [10] * 10 and np.all(np.diff(r.confidence) > 0)
    assert r.accuracy.tolist() == [0.0] * 5 + [1.0] * 5


def test_the_surest_share_is_read_first() -> None:
    confidence = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
    correct = np.array([1, 1, 1, 0, 1, 0, 0, 0, 0, 0])
    assert risk_coverage(confidence, correct, (0.3, 0.5, 1.0)) == {0.3: 1.0, 0.5: 0.8, 1.0: 0.4}


def test_the_likelihood_is_of_the_labelled_class() -> None:
    p = np.array([[0.5, 0.5], [0.9, 0.1]])
    assert negative_log_likelihood(p, [0, 1]) == pytest.approx(-(np.log(0.5) + np.log(0.1)) / 2)


@given(st.lists(st.floats(0.001, 1.0), min_size=8, max_size=8), st.floats(0.0, 1.0))
def test_a_confidence_becomes_the_largest_probability_and_never_changes_the_answer(weights: list[float], confidence: float) -> None:
    p = np.asarray(weights) / np.sum(weights)
    out = with_confidence(p, confidence)
    k = int(np.argmax(p))
    assert out.sum() == pytest.approx(1.0) and np.all(out >= 0)
    assert out[k] == pytest.approx(out.max()) and out[k] >= confidence - 1e-9  # raised only to keep the answer
    others = np.delete(np.arange(8), k)
    if out[others].sum() > 0:  # at a confidence of 1 the others are 0, their ratios undefined
        np.testing.assert_allclose(out[others] / out[others].sum(), p[others] / p[others].sum(), rtol=1e-6, atol=1e-12)


def test_a_confidence_below_the_runner_up_is_raised_to_keep_the_answer() -> None:
    out = with_confidence(np.array([0.5, 0.4, 0.1]), 0.2)
    assert out[0] == pytest.approx(out[1]) and out[0] == pytest.approx(0.4 / 0.9)
    np.testing.assert_allclose(with_confidence(np.array([0.5, 0.4, 0.1]), 0.8), [0.8, 0.16, 0.04])


def test_k2_makes_the_largest_probability_its_logistic_confidence() -> None:
    weights = (0.5, 1.0, -0.5, 1.5, -0.2, 0.03)
    calibration = ConfidenceCalibration("K2", weights=weights, bias=-1.0)
    p = np.array([0.6, 0.2, 0.1, 0.05, 0.02, 0.01, 0.01, 0.01])
    score = confidence_score(p, 10.0, 0.9, 5.0, 200.0)
    expected = 1 / (1 + np.exp(-(np.dot(weights, score) - 1.0)))
    out = calibration.calibrated(p, score)
    assert out.max() == pytest.approx(expected) and np.argmax(out) == 0
    assert score[0] == pytest.approx(np.log(0.6 / 0.4)) and score[2] == 1.0 and score[4] == pytest.approx(np.cos(np.radians(5.0)))
    assert confidence_score(p, None, None, 5.0, 200.0)[2:5].tolist() == [0.0, 0.0, 0.0]  # no landmarks: their numbers are 0
    assert len(score) == len(SCORE_NAMES)
    with pytest.raises(ValueError, match="score"):
        calibration.calibrated(p)


def test_a_calibration_is_one_of_the_declared_kinds_with_its_parameters() -> None:
    with pytest.raises(ValueError, match="K0, K1 or K2"):
        ConfidenceCalibration("K9")
    with pytest.raises(ValueError, match="weights"):
        ConfidenceCalibration("K2", weights=(1.0,))
    with pytest.raises(ValueError, match="positive"):
        ConfidenceCalibration("K1", temperature=-1.0)
    p = np.array([0.7, 0.2, 0.1])
    np.testing.assert_allclose(ConfidenceCalibration().calibrated(p), p)
    np.testing.assert_allclose(ConfidenceCalibration("K1", temperature=2.0).calibrated(p), tempered(p, 2.0))
