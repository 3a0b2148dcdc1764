from __future__ import annotations

import numpy as np

from service.tracking import Tracker


def test_a_person_keeps_their_id_while_walking() -> None:
    tracker = Tracker()
    ids = []
    for step in range(10):
        answer = tracker.update(np.array([[100.0 + 5 * step, 50.0, 30.0, 80.0]]), np.array([90.0]), step / 7)
        ids.append(answer[0].track_id)
    assert len(set(ids)) == 1


def test_two_people_get_two_ids_in_the_order_of_their_boxes() -> None:
    tracker = Tracker()
    first = tracker.update(np.array([[0.0, 0.0, 30.0, 80.0], [200.0, 0.0, 30.0, 80.0]]), np.array([0.0, 180.0]), 0.0)
    swapped = tracker.update(np.array([[201.0, 0.0, 30.0, 80.0], [1.0, 0.0, 30.0, 80.0]]), np.array([180.0, 0.0]), 0.1)
    assert [a.track_id for a in swapped] == [first[1].track_id, first[0].track_id]


def test_orientation_is_smoothed_on_the_circle() -> None:
    tracker = Tracker(smoothing=0.5)
    tracker.update(np.array([[0.0, 0.0, 30.0, 80.0]]), np.array([350.0]), 0.0)
    answer = tracker.update(np.array([[0.0, 0.0, 30.0, 80.0]]), np.array([10.0]), 0.1)
    assert min(answer[0].smoothed_deg, 360 - answer[0].smoothed_deg) < 1e-6  # 0°, not 180°


def test_stillness_counts_from_the_last_movement() -> None:
    tracker = Tracker()
    tracker.update(np.array([[0.0, 0.0, 30.0, 80.0]]), np.array([0.0]), 0.0)
    tracker.update(np.array([[40.0, 0.0, 30.0, 80.0]]), np.array([0.0]), 1.0)  # moved
    answer = tracker.update(np.array([[40.5, 0.0, 30.0, 80.0]]), np.array([0.0]), 3.5)
    assert answer[0].still_s == 2.5


def test_lost_tracks_are_forgotten() -> None:
    tracker = Tracker(max_misses=2)
    tracker.update(np.array([[0.0, 0.0, 30.0, 80.0]]), np.array([0.0]), 0.0)
    for t in range(3):
        tracker.update(np.zeros((0, 4)), np.zeros(0), 0.1 * (t + 1))
    assert tracker.tracks == []


def test_tracks_predict_their_boxes_at_constant_velocity() -> None:
    tracker = Tracker()
    tracker.update(np.array([[100.0, 50.0, 30.0, 80.0]]), np.array([90.0]), 0.0)
    tracker.update(np.array([[110.0, 50.0, 30.0, 80.0]]), np.array([90.0]), 1.0)
    predicted = tracker.predicted_boxes(2.0)
    assert predicted.shape == (1, 4) and 112.0 < predicted[0, 0] < 121.0  # moving right, smoothed
