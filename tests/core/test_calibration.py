"""facing.core.calibration: tempering keeps the answer, and the measures read known cases right."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from facing.core.calibration import negative_log_likelihood, reliability, risk_coverage, tempered


@given(st.lists(st.floats(0.001, 1.0), min_size=8, max_size=8), st.floats(0.1, 10.0))
def test_tempering_keeps_the_order_of_the_classes_and_sums_to_one(weights: list[float], temperature: float) -> None:
    p = np.asarray(weights) / np.sum(weights)
    t = tempered(p, temperature)
    assert t.sum() == pytest.approx(1.0) and np.argmax(t) == np.argmax(p)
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
