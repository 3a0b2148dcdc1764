from __future__ import annotations

import numpy as np
import pytest

from facing.service.tracking.kalman import BoxKalman


def test_the_filter_learns_a_constant_velocity_from_noisy_boxes() -> None:
    rng = np.random.default_rng(0)
    start = np.array([100.0, 50.0, 30.0, 80.0])
    kalman = BoxKalman(start)
    for step in range(1, 40):
        kalman.predict(0.1)
        truth = start + np.array([5.0, -2.0, 0.0, 0.0]) * step  # 50 px/s right, 20 px/s up
        kalman.update(truth + rng.normal(0, 1.5, 4))
    assert kalman.velocity[:2] == pytest.approx([50.0, -20.0], abs=6.0)
    ahead = kalman.predicted(1.0)
    assert ahead[0] == pytest.approx(start[0] + 5 * 39 + 50, abs=8.0)


def test_prediction_does_not_change_the_filter_and_boxes_keep_a_size() -> None:
    kalman = BoxKalman(np.array([0.0, 0.0, 10.0, 20.0]))
    before = kalman.state.copy()
    kalman.predicted(5.0)
    assert np.array_equal(kalman.state, before)
    kalman.state[6:] = [-100.0, -100.0]  # shrinking fast
    kalman.predict(1.0)
    assert (kalman.box[2:] >= 1.0).all()


def test_frames_may_come_at_any_interval() -> None:
    kalman = BoxKalman(np.array([0.0, 0.0, 30.0, 80.0]))
    for t, x in [(0.1, 5.0), (0.15, 7.5), (0.5, 25.0), (0.55, 27.5)]:  # 50 px/s, uneven gaps
        kalman.predict(t - getattr(kalman, "_t", 0.0))
        kalman._t = t  # type: ignore[attr-defined]
        kalman.update(np.array([x, 0.0, 30.0, 80.0]))
    assert kalman.velocity[0] == pytest.approx(50.0, rel=0.25)
