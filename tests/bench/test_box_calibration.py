from __future__ import annotations

import numpy as np
import pytest

from facing.bench.box_calibration import detection_f1, fit_box_calibration
from facing.core.boxes import BoxCalibration, iou_matrix, match_boxes


def test_identity_calibration_changes_nothing() -> None:
    boxes = np.array([[10.0, 20.0, 30.0, 60.0]])
    np.testing.assert_allclose(BoxCalibration().apply(boxes), boxes)


def test_a_fitted_calibration_recovers_a_known_shrink() -> None:
    rng = np.random.default_rng(0)
    truth = np.column_stack([rng.uniform(0, 500, 50), rng.uniform(0, 300, 50), rng.uniform(20, 40, 50), rng.uniform(60, 120, 50)])
    known = BoxCalibration(dx=0.02, dy=-0.05, sw=0.5, sh=0.75)
    # Loose boxes that the known calibration maps back onto the truth.
    w, h = truth[:, 2] / known.sw, truth[:, 3] / known.sh
    cx = truth[:, 0] + truth[:, 2] / 2 - known.dx * w
    cy = truth[:, 1] + truth[:, 3] / 2 - known.dy * h
    loose = np.column_stack([cx - w / 2, cy - h / 2, w, h])
    fitted = fit_box_calibration(list(zip(loose, truth)))
    assert fitted.sw == pytest.approx(0.5, abs=1e-3) and fitted.sh == pytest.approx(0.75, abs=1e-3)
    assert fitted.dx == pytest.approx(0.02, abs=1e-3) and fitted.dy == pytest.approx(-0.05, abs=1e-3)
    np.testing.assert_allclose(fitted.apply(loose), truth, atol=0.1)


def test_matching_is_one_to_one_and_respects_the_threshold() -> None:
    truth = np.array([[0.0, 0.0, 10.0, 10.0], [100.0, 0.0, 10.0, 10.0]])
    detected = np.array([[1.0, 1.0, 10.0, 10.0], [0.0, 0.0, 10.0, 10.0], [300.0, 0.0, 10.0, 10.0]])
    assert match_boxes(detected, truth, 0.5) == [(1, 0)]
    assert iou_matrix(detected, truth)[1, 0] == 1.0


def test_f1_counts_matches_over_frames() -> None:
    truth = [np.array([[0.0, 0.0, 10.0, 10.0]]), np.array([[0.0, 0.0, 10.0, 10.0]])]
    detected = [np.array([[0.0, 0.0, 10.0, 10.0]]), np.zeros((0, 4))]
    assert detection_f1(detected, truth) == {"precision": 1.0, "recall": 0.5, "f1": pytest.approx(0.6667, abs=1e-4)}
