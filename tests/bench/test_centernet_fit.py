"""bench.centernet_fit: the val and reserved persons tune nothing, and the fit gives the bundled settings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from facing.bench import centernet_fit
from facing.service.perception.detectors.centernet import FITTED_MIN_HEIGHT, FITTED_SCORE_THRESHOLD


def test_detections_of_persons_that_may_not_tune_are_left_out_of_the_count() -> None:
    boxes = np.array([[0, 0, 10, 20], [100, 0, 10, 20], [200, 0, 10, 20]], dtype=np.float64)
    others = np.array([[101, 0, 10, 20], [400, 0, 10, 20]], dtype=np.float64)
    assert centernet_fit.without_others(boxes, others).tolist() == [[0, 0, 10, 20], [200, 0, 10, 20]]
    assert centernet_fit.without_others(boxes, np.zeros((0, 4))).shape == (3, 4)
    assert centernet_fit.without_others(np.zeros((0, 4)), others).shape == (0, 4)


@pytest.mark.slow
def test_the_fit_on_pets_train_persons_gives_the_bundled_threshold_and_height(video_path: Path) -> None:
    report = centernet_fit.fit(every=4)
    assert (report["chosen"]["threshold"], report["chosen"]["min_height"]) == (FITTED_SCORE_THRESHOLD, FITTED_MIN_HEIGHT)
    without_height = next(r for r in report["grid"] if r["threshold"] == FITTED_SCORE_THRESHOLD and r["min_height"] == 0)
    assert report["chosen"]["precision"] > without_height["precision"] + 0.3  # the height is what removes the cones
