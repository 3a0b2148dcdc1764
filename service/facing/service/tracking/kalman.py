"""A constant-velocity Kalman filter for one person's box: state [cx, cy, w, h] and their rates.

Noise scales with the box height, so a person 60 px tall and one 300 px tall are tracked
alike; frames may arrive at any interval (a stream drops frames), so every step takes its own
``dt``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_OBSERVE = np.hstack([np.eye(4), np.zeros((4, 4))])  # we measure the box, not its rates


def box_to_centre(box: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y, w, h = box
    return np.array([x + w / 2, y + h / 2, w, h], dtype=np.float64)


def centre_to_box(state: NDArray[np.float64]) -> NDArray[np.float64]:
    cx, cy, w, h = state[:4]
    return np.array([cx - w / 2, cy - h / 2, w, h], dtype=np.float64)


class BoxKalman:
    def __init__(
        self,
        box: NDArray[np.float64],
        position_noise: float = 0.05,  # measurement σ, box heights
        acceleration_noise: float = 1.0,  # process σ, box heights per second²
    ) -> None:
        self.position_noise = position_noise
        self.acceleration_noise = acceleration_noise
        self.state = np.concatenate([box_to_centre(np.asarray(box, dtype=np.float64)), np.zeros(4)])
        h = max(float(box[3]), 1.0)
        # Unknown rates at the start: up to about two box heights a second.
        self.covariance = np.diag(np.concatenate([np.full(4, (position_noise * h) ** 2), np.full(4, (2.0 * h) ** 2)]))

    @property
    def box(self) -> NDArray[np.float64]:
        return centre_to_box(self.state)

    @property
    def velocity(self) -> NDArray[np.float64]:
        """[vcx, vcy, vw, vh] in pixels per second."""
        return np.asarray(self.state[4:], dtype=np.float64)

    def _transition(self, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        f = np.eye(8)
        f[:4, 4:] = dt * np.eye(4)
        h = max(float(self.state[3]), 1.0)
        # Piecewise-constant white acceleration, per coordinate.
        q1 = np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]]) * (self.acceleration_noise * h) ** 2
        q = np.zeros((8, 8))
        for i in range(4):
            q[np.ix_([i, i + 4], [i, i + 4])] = q1
        return f, q

    def predicted(self, dt: float) -> NDArray[np.float64]:
        """The box ``dt`` seconds ahead, without changing the filter."""
        f, _ = self._transition(max(dt, 0.0))
        return centre_to_box(f @ self.state)

    def predict(self, dt: float) -> None:
        f, q = self._transition(max(dt, 0.0))
        self.state = f @ self.state
        self.state[2:4] = np.maximum(self.state[2:4], 1.0)
        self.covariance = f @ self.covariance @ f.T + q

    def update(self, box: NDArray[np.float64]) -> None:
        measured = box_to_centre(np.asarray(box, dtype=np.float64))
        r = np.eye(4) * (self.position_noise * max(float(measured[3]), 1.0)) ** 2
        innovation = measured - _OBSERVE @ self.state
        s = _OBSERVE @ self.covariance @ _OBSERVE.T + r
        gain = np.linalg.solve(s, _OBSERVE @ self.covariance).T
        self.state = self.state + gain @ innovation
        self.covariance = (np.eye(8) - gain @ _OBSERVE) @ self.covariance
