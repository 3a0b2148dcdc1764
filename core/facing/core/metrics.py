"""Orientation accuracy measures (pure numpy), shared by training, evaluation and benchmarks."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from facing.core.orientation import NUM_CLASSES, angle_from_probabilities, circular_difference_deg, class_to_angle


@dataclass(frozen=True)
class OrientationMetrics:
    count: int
    top1: float  # fraction of crops whose predicted class is the label
    within_one_class: float  # predicted class at most one class (45°) from the label, circularly
    mae_class_deg: float  # mean |θ − predicted class centre|
    mae_continuous_deg: float  # mean |θ − circular mean of the probabilities|

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def class_distance(a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.int64]:
    """How many classes apart two labels are, going the short way round (0…4)."""
    d = np.abs(np.asarray(a) - np.asarray(b)) % NUM_CLASSES
    return np.asarray(np.minimum(d, NUM_CLASSES - d), dtype=np.int64)


def orientation_metrics(
    probabilities: NDArray[np.floating], labels: NDArray[np.int64], theta_deg: NDArray[np.float64]
) -> OrientationMetrics:
    predicted = np.argmax(probabilities, axis=1)
    continuous = angle_from_probabilities(probabilities)
    return OrientationMetrics(
        count=int(len(labels)),
        top1=float(np.mean(predicted == labels)),
        within_one_class=float(np.mean(class_distance(predicted, labels) <= 1)),
        mae_class_deg=float(np.mean(np.abs(circular_difference_deg(theta_deg, class_to_angle(predicted))))),
        mae_continuous_deg=float(np.mean(np.abs(circular_difference_deg(theta_deg, continuous)))),
    )


def confusion_matrix(predicted: NDArray[np.int64], labels: NDArray[np.int64]) -> NDArray[np.int64]:
    """Rows are labels, columns predictions, as the paper's Table II."""
    matrix = np.zeros((NUM_CLASSES, NUM_CLASSES), dtype=np.int64)
    np.add.at(matrix, (labels, predicted), 1)
    return matrix
