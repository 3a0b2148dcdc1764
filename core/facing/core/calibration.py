"""Whether a route's confidence means what it says: tempering, and the measures of calibration.

``tempered`` is what the service applies; the rest measure answers against labels: the expected
calibration error over equal-count bins, the reliability diagram (how often answers of each
confidence are right) and the risk–coverage curve (top-1 of the surest share of the answers).
Pure numpy, so that the service, the benchmarks and the tests compute them one way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def tempered(probabilities: ArrayLike, temperature: float) -> NDArray[np.float64]:
    """Class probabilities (..., K) with their logits divided by ``temperature``: above 1 flatter,
    below 1 sharper; the order of the classes, and so the answer, unchanged."""
    if not temperature > 0:
        raise ValueError(f"a temperature must be positive, got {temperature}")
    log = np.log(np.clip(np.asarray(probabilities, dtype=np.float64), 1e-12, None)) / temperature
    out = np.exp(log - log.max(axis=-1, keepdims=True))
    result: NDArray[np.float64] = out / out.sum(axis=-1, keepdims=True)
    return result


def negative_log_likelihood(probabilities: ArrayLike, labels: ArrayLike) -> float:
    p = np.asarray(probabilities, dtype=np.float64)
    chosen = p[np.arange(len(p)), np.asarray(labels, dtype=np.int64)]
    return float(-np.mean(np.log(np.clip(chosen, 1e-12, None))))


@dataclass(frozen=True)
class Reliability:
    """Answers in equal-count bins of confidence: each bin's mean confidence, its share right and its size."""

    confidence: NDArray[np.float64]
    accuracy: NDArray[np.float64]
    count: NDArray[np.int64]

    @property
    def expected_calibration_error(self) -> float:
        """The gap between confidence and accuracy, averaged over the answers."""
        weights = self.count / max(int(self.count.sum()), 1)
        return float(np.sum(weights * np.abs(self.confidence - self.accuracy)))


def reliability(confidence: ArrayLike, correct: ArrayLike, bins: int = 10) -> Reliability:
    """The answers sorted by confidence and cut into ``bins`` equal-count bins (deciles by default)."""
    c = np.asarray(confidence, dtype=np.float64)
    right = np.asarray(correct, dtype=np.float64)
    if c.shape != right.shape or c.ndim != 1:
        raise ValueError(f"one confidence per answer: {c.shape} confidences, {right.shape} answers")
    order = np.argsort(c, kind="stable")
    parts = [part for part in np.array_split(order, min(bins, len(c))) if len(part)]
    return Reliability(
        np.array([c[p].mean() for p in parts]),
        np.array([right[p].mean() for p in parts]),
        np.array([len(p) for p in parts], dtype=np.int64),
    )


def risk_coverage(confidence: ArrayLike, correct: ArrayLike, coverages: Sequence[float] = (0.3, 0.5, 0.7, 1.0)) -> dict[float, float]:
    """Top-1 of the surest ``coverage`` share of the answers, for each coverage."""
    c = np.asarray(confidence, dtype=np.float64)
    right = np.asarray(correct, dtype=np.float64)
    order = np.argsort(-c, kind="stable")
    out = {}
    for share in coverages:
        if not 0 < share <= 1:
            raise ValueError(f"a coverage is a share in (0, 1], got {share}")
        kept = order[: max(1, int(round(share * len(c))))]
        out[share] = float(right[kept].mean()) if len(c) else float("nan")
    return out
