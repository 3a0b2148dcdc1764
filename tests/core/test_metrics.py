from __future__ import annotations

import numpy as np

from facing.core.metrics import class_distance, confusion_matrix, orientation_metrics


def test_class_distance_goes_the_short_way_round() -> None:
    np.testing.assert_array_equal(class_distance(np.array([0, 0, 1, 7]), np.array([7, 4, 6, 1])), [1, 4, 3, 2])


def test_perfect_predictions_score_perfectly() -> None:
    labels = np.array([0, 2, 5])
    m = orientation_metrics(np.eye(8)[labels], labels, labels * 45.0)
    assert m.top1 == 1.0 and m.within_one_class == 1.0
    assert m.mae_class_deg == 0.0 and m.mae_continuous_deg < 1e-9


def test_neighbour_errors_count_within_one_class() -> None:
    labels = np.array([0, 0])
    m = orientation_metrics(np.eye(8)[[1, 4]], labels, np.array([0.0, 10.0]))
    assert m.top1 == 0.0 and m.within_one_class == 0.5
    assert m.mae_class_deg == (45.0 + 170.0) / 2


def test_confusion_matrix_rows_are_labels() -> None:
    matrix = confusion_matrix(np.array([1, 1, 2]), np.array([0, 1, 2]))
    assert matrix[0, 1] == 1 and matrix[1, 1] == 1 and matrix[2, 2] == 1 and matrix.sum() == 3
