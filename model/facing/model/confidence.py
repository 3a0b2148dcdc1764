"""Fitting an answer's confidence to labelled people (issue 38's variants, ``docs/variants.md``).

The service applies a ``ConfidenceCalibration`` (``facing.core.calibration``, numpy only); this
fits one: K1's temperature by the labels' log-likelihood, K2's logistic model of "the class is
right" by its log loss with a small ridge. ``leave_one_source_out`` fits on every source but one and
applies the fit to the one left out, the rule the variants are chosen by.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize, minimize_scalar

from facing.core.calibration import SCORE_NAMES, ConfidenceCalibration, negative_log_likelihood, tempered

RIDGE = 1e-3  # per person: keeps K2 finite where a score's column hardly varies (declared with K2)


def fit_temperature(probabilities: ArrayLike, labels: ArrayLike) -> ConfidenceCalibration:
    """K1: the temperature that gives the labels the most likelihood (searched over 0.05…20)."""
    p, y = np.asarray(probabilities, dtype=np.float64), np.asarray(labels, dtype=np.int64)
    found = minimize_scalar(
        lambda log_t: negative_log_likelihood(tempered(p, float(np.exp(log_t))), y), bounds=(-3.0, 3.0), method="bounded"
    )
    return ConfidenceCalibration("K1", temperature=float(np.exp(found.x)))


def fit_logistic(scores: ArrayLike, right: ArrayLike) -> ConfidenceCalibration:
    """K2: P(right) = σ(w · score + b), fitted by log loss; the scores are standardised for the
    search and the weights given back on the raw scores."""
    x, r = np.asarray(scores, dtype=np.float64), np.asarray(right, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != len(SCORE_NAMES) or len(x) != len(r):
        raise ValueError(f"one score of {len(SCORE_NAMES)} numbers per answer: got {x.shape} scores, {r.shape} answers")
    mean, scale = x.mean(axis=0), x.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    z = (x - mean) / scale

    def loss(parameters: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        w, b = parameters[:-1], parameters[-1]
        logit = z @ w + b
        # log(1 + e^l) − r·l, and its gradient (σ(l) − r)
        value = float(np.mean(np.logaddexp(0.0, logit) - r * logit) + RIDGE * np.dot(w, w))
        residual = 1.0 / (1.0 + np.exp(-logit)) - r
        grad = np.concatenate([z.T @ residual / len(r) + 2 * RIDGE * w, [residual.mean()]])
        return value, grad

    found = minimize(loss, np.zeros(x.shape[1] + 1), jac=True, method="L-BFGS-B")
    w, b = found.x[:-1] / scale, float(found.x[-1] - np.dot(found.x[:-1], mean / scale))
    return ConfidenceCalibration("K2", weights=tuple(float(v) for v in w), bias=b)


Fit = Callable[[NDArray[np.int64]], ConfidenceCalibration]  # the people to fit on → a calibration


def leave_one_source_out(
    sources: Sequence[str], fit: Fit, apply: Callable[[ConfidenceCalibration, NDArray[np.int64]], NDArray[np.float64]]
) -> NDArray[np.float64]:
    """Each person's calibrated confidence from the calibration fitted on every other source:
    ``fit`` takes the indices to fit on, ``apply`` a calibration and the indices to answer for."""
    names = np.asarray(sources)
    out = np.full(len(names), np.nan)
    for source in dict.fromkeys(sources):
        held_out = np.flatnonzero(names == source)
        out[held_out] = apply(fit(np.flatnonzero(names != source)), held_out)
    return out
