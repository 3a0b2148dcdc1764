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


# K2's score (docs/variants.md, issue 38), in this order.
SCORE_NAMES = (
    "log-odds of the largest probability",
    "gap between the two largest probabilities",
    "landmarks read (1) or not (0)",
    "the landmarks' confidence (0 without)",
    "cos of the landmarks' θ against the answer (0 without)",
    "log of the box's height in pixels",
)


def confidence_score(
    probabilities: ArrayLike, landmark_deg: float | None, landmark_confidence: float | None, answer_deg: float, height_px: float
) -> NDArray[np.float64]:
    """One answer's six numbers K2 reads (``SCORE_NAMES``): all things the route has computed."""
    p = np.sort(np.clip(np.asarray(probabilities, dtype=np.float64), 1e-6, 1 - 1e-6))[::-1]
    read = landmark_deg is not None
    agreement = float(np.cos(np.radians(answer_deg - landmark_deg))) if landmark_deg is not None else 0.0
    return np.array(
        [
            float(np.log(p[0] / (1 - p[0]))),
            float(p[0] - p[1]),
            1.0 if read else 0.0,
            float(landmark_confidence or 0.0) if read else 0.0,
            agreement,
            float(np.log(max(height_px, 1.0))),
        ]
    )


def with_confidence(probabilities: ArrayLike, confidence: float) -> NDArray[np.float64]:
    """``probabilities`` rescaled so that their largest is ``confidence`` and the rest keep their
    ratios. The answer cannot change: a confidence below what keeps the largest the largest (the
    runner-up's share after rescaling) is raised to it."""
    p = np.asarray(probabilities, dtype=np.float64)
    k = int(np.argmax(p))
    rest = 1.0 - p[k]
    if rest <= 1e-12:
        out = np.full_like(p, (1.0 - confidence) / max(len(p) - 1, 1))
        out[k] = confidence
        return out
    runner_up = float(np.max(np.delete(p, k)))
    floor = runner_up / (rest + runner_up)  # c = runner_up × (1 − c) / rest
    c = float(np.clip(confidence, floor, 1.0))
    scaled: NDArray[np.float64] = p * (1.0 - c) / rest
    scaled[k] = c
    return scaled


@dataclass(frozen=True)
class ConfidenceCalibration:
    """How an answer's ``confidence`` is made (docs/variants.md, issue 38): ``kind`` K0 (the largest
    probability as it is), K1 (``temperature``) or K2 (a logistic model, ``weights`` · score + ``bias``)."""

    kind: str = "K0"
    temperature: float = 1.0
    weights: tuple[float, ...] = ()
    bias: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("K0", "K1", "K2"):
            raise ValueError(f"a confidence calibration is K0, K1 or K2, not {self.kind!r}")
        if not self.temperature > 0:
            raise ValueError(f"a temperature must be positive, got {self.temperature}")
        if self.kind == "K2" and len(self.weights) != len(SCORE_NAMES):
            raise ValueError(f"K2 weighs {len(SCORE_NAMES)} numbers, got {len(self.weights)} weights")

    @property
    def reads_score(self) -> bool:
        """Whether ``calibrated`` needs the answer's ``confidence_score`` (only K2 does)."""
        return self.kind == "K2"

    def calibrated(self, probabilities: ArrayLike, score: ArrayLike | None = None) -> NDArray[np.float64]:
        """The answer's probabilities, calibrated: their largest is the confidence. K2 needs the
        answer's ``confidence_score``."""
        p = np.asarray(probabilities, dtype=np.float64)
        if self.kind == "K0":
            plain: NDArray[np.float64] = p / p.sum()
            return plain
        if self.kind == "K1":
            return tempered(p, self.temperature)
        if score is None:
            raise ValueError("K2 reads the answer's score (confidence_score)")
        logit = float(np.dot(self.weights, np.asarray(score, dtype=np.float64)) + self.bias)
        return with_confidence(p / p.sum(), 1.0 / (1.0 + np.exp(-logit)))


UNCALIBRATED = ConfidenceCalibration()  # K0: the probabilities as the route gives them
